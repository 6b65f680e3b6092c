"""Small timing helper shared by the benchmark scripts.

Usage::

    from common import Benchmark, make_parser

    args = make_parser("what this script times").parse_args()
    bench = Benchmark(warmup=1, repeat=7)
    res = bench.run("rpy apply", fn, n=1000, platform="cpu", pairs=1000**2)
    print(res["median_ms"])

Each :meth:`Benchmark.run` prints one human-readable line and one JSON line
(prefixed ``JSON``), so a log can be grepped for machine-readable results.
Timings use ``time.perf_counter``: wall-clock, because the kernels are
parallel.  On a shared machine the median and the interquartile range are
reported rather than the mean.
"""

from __future__ import annotations

import argparse
import json
import os
import platform as _pyplatform
import time

import numpy as np

__all__ = ["Benchmark", "make_parser", "machine_info"]


def machine_info():
    """A few facts about the machine the timings come from."""
    info = {
        "python": _pyplatform.python_version(),
        "machine": _pyplatform.machine(),
        "cpus": os.cpu_count(),
    }
    try:
        import numba

        info["numba"] = numba.__version__
        info["numba_threads"] = numba.get_num_threads()
    except ImportError:  # numba is optional for the reference platform
        pass
    info["numpy"] = np.__version__
    return info


def make_parser(description):
    """argparse parser with the options every benchmark understands."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--platform", action="append", default=None,
                        help="platform to time (repeatable; default: every one that loads)")
    parser.add_argument("-N", "--sizes", type=int, nargs="+", default=None,
                        help="numbers of beads to time")
    parser.add_argument("--repeat", type=int, default=7,
                        help="timed calls per case (default 7)")
    parser.add_argument("--warmup", type=int, default=1,
                        help="untimed calls per case before timing (default 1)")
    parser.add_argument("--json-only", action="store_true",
                        help="print only the JSON lines")
    return parser


class Benchmark:
    """Time a callable: ``warmup`` untimed calls, then ``repeat`` timed ones.

    Parameters
    ----------
    warmup, repeat : int
    quiet : bool
        Print only the JSON line of each case.
    """

    def __init__(self, warmup=1, repeat=7, quiet=False):
        if repeat < 1:
            raise ValueError("repeat must be at least 1")
        self.warmup = int(warmup)
        self.repeat = int(repeat)
        self.quiet = bool(quiet)
        self.results = []

    def measure(self, fn):
        """Seconds of each timed call of ``fn()`` (after the warm-up calls)."""
        for _ in range(self.warmup):
            fn()
        times = np.empty(self.repeat)
        for k in range(self.repeat):
            t0 = time.perf_counter()
            fn()
            times[k] = time.perf_counter() - t0
        return times

    def run(self, name, fn, pairs=None, **fields):
        """Time ``fn``, print the result and return it as a dict.

        ``pairs`` (optional) is the number of pair evaluations one call stands
        for; the rate pairs/s is then reported.  Extra keyword ``fields`` are
        copied into the result (e.g. ``n=1000, platform="cpu"``).
        """
        times = self.measure(fn)
        q1, med, q3 = np.percentile(times, [25, 50, 75])
        res = {"name": name, **fields,
               "median_ms": 1e3 * med, "iqr_ms": 1e3 * (q3 - q1),
               "min_ms": 1e3 * times.min(), "repeat": self.repeat}
        if pairs is not None:
            res["pairs_per_s"] = pairs / med
        self.results.append(res)
        self.report(res)
        return res

    def report(self, res):
        """Print one result: a readable line (unless quiet) and a JSON line."""
        if not self.quiet:
            extra = "".join(f" {k}={v}" for k, v in res.items()
                            if k not in ("name", "median_ms", "iqr_ms", "min_ms",
                                         "repeat", "pairs_per_s"))
            rate = (f"  {res['pairs_per_s']:.3g} pairs/s" if "pairs_per_s" in res else "")
            print(f"{res['name']:<34s}{extra:<28s} {res['median_ms']:10.3f} ms "
                  f"(IQR {res['iqr_ms']:.3f}, min {res['min_ms']:.3f}){rate}", flush=True)
        print("JSON " + json.dumps(res, sort_keys=True), flush=True)

    def note(self, text):
        """Print a remark (suppressed with quiet)."""
        if not self.quiet:
            print(text, flush=True)
