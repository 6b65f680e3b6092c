"""OpenMM reporters: HSHAKE's solver diagnostics, and state data in seconds.

* :class:`HSHAKEReporter`: the integrator's per-step diagnostics (iterations,
  residuals, sub-steps) as CSV;
* :class:`ColloidDataReporter`: :class:`openmm.app.StateDataReporter` for
  runs in seconds — the same interface and options, where they mean
  something for overdamped dynamics, with the time in seconds and the speed
  in simulated seconds per wall-clock hour (OpenMM's reporter prints
  δt = 0.01 s as 1e10 ps and the speed in ns/day, as 1e15).

Both give the time exactly: the Context's step count times the integrator's
fixed step size (0.03 s after 3 steps of 0.01 s, not 0.030000000000000002),
or the Context's time for variable-step integrators (see
:func:`exact_time`).
"""

from __future__ import annotations

import bz2
import gzip
import math
import os
import time as _time

import openmm
import openmm.unit as u

__all__ = ["HSHAKEReporter", "ColloidDataReporter", "exact_time"]

#: Picoseconds per second (OpenMM's times are ps).
_PS_PER_S = 1e12


def _variable_step(integrator):
    """Whether ``integrator`` chooses its own step sizes."""
    from .variable import VariableHSHAKEIntegrator

    return isinstance(integrator, (VariableHSHAKEIntegrator, openmm.VariableLangevinIntegrator,
                                   openmm.VariableVerletIntegrator))


def exact_time(simulation, state=None):
    """The simulated time of ``simulation`` in seconds, as exact as a double allows.

    For a fixed-step integrator, n δt / 10¹² with n the Context's step count
    and δt the integrator's step size in ps: one rounding, so 3 steps of
    0.01 s give 0.03 s.  The Context's own time is used instead for
    variable-step integrators (:class:`VariableHSHAKEIntegrator`, OpenMM's
    ``Variable*Integrator``), and whenever n δt disagrees with it by more than
    1e-8 relative (the step size was changed during the run, or the time or
    the step count was set).

    Parameters
    ----------
    simulation : openmm.app.Simulation
    state : openmm.State, optional
        A State of the Context (its time is used); default a new one.

    Returns
    -------
    float
        Seconds.

    Notes
    -----
    OpenMM adds δt to the Context's time at every step (so does
    :class:`HSHAKEIntegrator`); for δt = 0.01 s = 1e10 ps the sum is exact
    in double precision up to 2⁵³ ps (900 719 steps), so the two agree;
    it is the conversion ``value_in_unit(second)`` (a product with 1e-12)
    that adds the spurious digits, avoided here by dividing by 10¹².
    """
    if state is None:
        state = simulation.context.getState()
    t = state.getTime().value_in_unit(u.picosecond)
    integrator = simulation.integrator
    if not _variable_step(integrator):
        dt = integrator.getStepSize().value_in_unit(u.picosecond)
        product = simulation.context.getStepCount() * dt
        if abs(product - t) <= 1e-8 * max(abs(t), abs(dt)):
            t = product
    return t / _PS_PER_S


_COLUMNS = (
    ("Step", lambda sim, rep, state: sim.currentStep),
    ("Time (ps)", lambda sim, rep, state: sim.context.getTime().value_in_unit(u.picosecond)),
    ("Iterations", lambda sim, rep, state: rep.solve.nit),
    ("Mean iterations", lambda sim, rep, state: sim.integrator.statistics.mean_iterations),
    ("Mobility products", lambda sim, rep, state: rep.n_mobility_products),
    ("Max relative residual", lambda sim, rep, state: rep.solve.residual),
    ("Worst constraint", lambda sim, rep, state: rep.solve.worst_constraint),
    ("Step wall time (s)", lambda sim, rep, state: rep.wall_time),
    # added after release 0.1.0: the stability sub-steps and the adaptive step
    ("Sub-steps", lambda sim, rep, state: rep.n_substeps),
    ("Step size (ps)", lambda sim, rep, state: rep.timestep),
    # added after the sub-steps: the simulated time in seconds (exact_time)
    ("Time (s)", lambda sim, rep, state: exact_time(sim, state)),
)


def _open(file, append):
    """(stream, owned): a path opened for text (``.gz``, ``.bz2`` compressed), or the stream."""
    if not isinstance(file, (str, os.PathLike)):
        return file, False
    path = os.fspath(file)
    mode = "at" if append else "wt"
    if path.endswith(".gz"):
        return gzip.open(path, mode), True
    if path.endswith(".bz2"):
        return bz2.open(path, mode), True
    return open(path, mode[0]), True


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

    Notes
    -----
    The columns, in order: "Step", "Time (ps)" (the Context's time),
    "Iterations", "Mean iterations", "Mobility products", "Max relative
    residual", "Worst constraint", "Step wall time (s)", "Sub-steps", "Step
    size (ps)" and "Time (s)" (:func:`exact_time`).  Columns are only ever
    added at the end, so that readers by position keep working.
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
        values = [fn(simulation, report, state) for _, fn in _COLUMNS]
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


def _clock(seconds):
    """Wall-clock seconds as [d:]h:mm:ss, m:ss or 0:ss, as StateDataReporter writes them."""
    seconds = int(seconds)
    days, seconds = divmod(seconds, 86400)
    hours, seconds = divmod(seconds, 3600)
    minutes, seconds = divmod(seconds, 60)
    if days > 0:
        return "%d:%d:%02d:%02d" % (days, hours, minutes, seconds)
    if hours > 0:
        return "%d:%02d:%02d" % (hours, minutes, seconds)
    if minutes > 0:
        return "%d:%02d" % (minutes, seconds)
    return "0:%02d" % seconds


# ColloidDataReporter's columns: (the option's attribute, the column title), in order.
_STATE_COLUMNS = (("_progress", "Progress (%)"), ("_step", "Step"), ("_time", "Time (s)"),
                  ("_potential_energy", "Potential Energy (kJ/mole)"),
                  ("_speed", "Speed (simulated s per wall-clock hour)"),
                  ("_elapsed_time", "Elapsed Wall Time (s)"),
                  ("_remaining_time", "Wall Time Remaining"))


class ColloidDataReporter:
    """:class:`openmm.app.StateDataReporter` in seconds, for colloids.

    Writes the step, the simulated time in seconds, the potential energy and
    the progress of a run in CSV, with the interface and the options of
    OpenMM's StateDataReporter that mean something for overdamped dynamics
    (kinetic energy, temperature, volume and density do not: the beads have
    no inertia, and a scene has no periodic box).  Append it to
    ``simulation.reporters``.

    Parameters
    ----------
    file : str, os.PathLike or file-like
        Path (``.gz`` and ``.bz2`` are compressed) or open text file.
    reportInterval : int
        Steps between reports.
    step : bool
        Column "Step": the Context's step count.
    time : bool
        Column "Time (s)": the simulated time in seconds, exact
        (:func:`exact_time`).
    potentialEnergy : bool
        Column "Potential Energy (kJ/mole)" (all force groups, as OpenMM's).
    progress : bool
        Column "Progress (%)"; needs ``totalSteps``.
    remainingTime : bool
        Column "Wall Time Remaining" (wall clock, [d:]h:mm:ss as OpenMM's);
        needs ``totalSteps``.
    speed : bool
        Column "Speed (simulated s per wall-clock hour)", since the first
        report ("--" at the first report).
    elapsedTime : bool
        Column "Elapsed Wall Time (s)": wall-clock seconds since the first
        report.
    separator : str
    totalSteps : int, optional
        Steps of the whole run (progress and remaining time).
    append : bool
        Append to an existing file, without writing the header line.

    Raises
    ------
    ValueError
        If ``progress`` or ``remainingTime`` is asked for without
        ``totalSteps``; at a report, if the potential energy is NaN or
        infinite.

    Examples
    --------
    >>> reporter = ColloidDataReporter("state.csv", 10, step=True, time=True,
    ...                                potentialEnergy=True)  # doctest: +SKIP

    writes ``#"Step","Time (s)","Potential Energy (kJ/mole)"`` and then
    ``10,0.1,-1234.5`` for δt = 0.01 s.
    """

    def __init__(self, file, reportInterval, step=False, time=False, potentialEnergy=False,
                 progress=False, remainingTime=False, speed=False, elapsedTime=False,
                 separator=",", totalSteps=None, append=False):
        interval = int(reportInterval)
        if interval < 1:
            raise ValueError(f"reportInterval must be a positive number of steps, got "
                             f"{reportInterval!r}")
        if (progress or remainingTime) and totalSteps is None:
            raise ValueError("reporting progress or remaining time requires totalSteps")
        self._interval = interval
        self._step = bool(step)
        self._time = bool(time)
        self._potential_energy = bool(potentialEnergy)
        self._progress = bool(progress)
        self._remaining_time = bool(remainingTime)
        self._speed = bool(speed)
        self._elapsed_time = bool(elapsedTime)
        self._separator = separator
        self._total_steps = None if totalSteps is None else int(totalSteps)
        self._append = bool(append)
        self._includes = ["energy"] if self._potential_energy else []
        self._out, self._own = _open(file, self._append)
        self._initialized = False

    def headers(self):
        """The column titles, in order (without quotes)."""
        return [title for option, title in _STATE_COLUMNS if getattr(self, option)]

    def describeNextReport(self, simulation):
        steps = self._interval - simulation.currentStep % self._interval
        return {"steps": steps, "periodic": None, "include": list(self._includes)}

    def report(self, simulation, state):
        clock = _time.time()
        seconds = exact_time(simulation, state)
        if not self._initialized:
            if not self._append:
                quoted = f'"{self._separator}"'.join(self.headers())
                print(f'#"{quoted}"', file=self._out)
            self._initial_clock = clock
            self._initial_seconds = seconds
            self._initial_steps = simulation.currentStep
            self._initialized = True
        values = []
        step = simulation.currentStep
        if self._progress:
            values.append("%.1f%%" % (100.0 * step / self._total_steps))
        if self._step:
            values.append(step)
        if self._time:
            values.append(seconds)
        if self._potential_energy:
            energy = state.getPotentialEnergy().value_in_unit(u.kilojoule_per_mole)
            if not math.isfinite(energy):
                raise ValueError(f"the potential energy is {energy} at step {step}")
            values.append(energy)
        elapsed = clock - self._initial_clock
        if self._speed:
            if elapsed > 0.0:
                values.append("%.3g" % ((seconds - self._initial_seconds) / (elapsed / 3600.0)))
            else:
                values.append("--")
        if self._elapsed_time:
            values.append(elapsed)
        if self._remaining_time:
            done = step - self._initial_steps
            if done == 0:
                values.append("--")
            else:
                total = (self._total_steps - self._initial_steps) * elapsed / done
                values.append(_clock(total - elapsed))
        print(self._separator.join(str(v) for v in values), file=self._out)
        try:
            self._out.flush()
        except AttributeError:  # pragma: no cover - streams without flush
            pass

    def close(self):
        """Close the file if this reporter opened it."""
        if self._own and not self._out.closed:
            self._out.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # pragma: no cover - interpreter shutdown
            pass
