"""An OpenMM reporter for HSHAKE's solver diagnostics."""

from __future__ import annotations

import openmm.unit as u

__all__ = ["HSHAKEReporter"]

_COLUMNS = (
    ("Step", lambda sim, rep: sim.currentStep),
    ("Time (ps)", lambda sim, rep: sim.context.getTime().value_in_unit(u.picosecond)),
    ("Iterations", lambda sim, rep: rep.solve.nit),
    ("Mean iterations", lambda sim, rep: sim.integrator.statistics.mean_iterations),
    ("Mobility products", lambda sim, rep: rep.n_mobility_products),
    ("Max relative residual", lambda sim, rep: rep.solve.residual),
    ("Worst constraint", lambda sim, rep: rep.solve.worst_constraint),
    ("Step wall time (s)", lambda sim, rep: rep.wall_time),
    # added after release 0.1.0: the stability sub-steps and the adaptive step
    ("Sub-steps", lambda sim, rep: rep.n_substeps),
    ("Step size (ps)", lambda sim, rep: rep.timestep),
)


class HSHAKEReporter:
    """Write the integrator's per-step diagnostics as CSV.

    Follows OpenMM's reporter protocol (``describeNextReport``/``report``),
    so it is appended to ``simulation.reporters`` like
    :class:`openmm.app.StateDataReporter`.

    Parameters
    ----------
    file : str or file-like
        Path or open text file.
    reportInterval : int
        Steps between reports.
    separator : str
        Column separator.
    """

    def __init__(self, file, reportInterval, separator=","):
        self._own = isinstance(file, str)
        self._out = open(file, "w") if self._own else file
        self._interval = int(reportInterval)
        self._sep = separator
        self._header_written = False

    def describeNextReport(self, simulation):
        steps = self._interval - simulation.currentStep % self._interval
        return {"steps": steps, "periodic": None, "include": []}

    def report(self, simulation, state):
        report = getattr(simulation.integrator, "last_report", None)
        if report is None:
            return
        if not self._header_written:
            self._out.write("#" + self._sep.join(f'"{name}"' for name, _ in _COLUMNS) + "\n")
            self._header_written = True
        values = [fn(simulation, report) for _, fn in _COLUMNS]
        self._out.write(self._sep.join(str(v) for v in values) + "\n")
        self._out.flush()

    def close(self):
        if self._own:
            self._out.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # pragma: no cover - interpreter shutdown
            pass
