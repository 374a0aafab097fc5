"""Regression-testing one FMU in isolation against a recorded reference trace.

Behind ``quav-ftc fmu-test FMU --inputs CSV --reference CSV [--rtol R] [--atol A] [--parameter NAME=VALUE ...]``.
The FMU runs alone on the recorded inputs, hosted as in a co-simulation: by a
:class:`~quav_ftc.cosim.components.Component`, with its logger, its parameter checks and the raw FMI
calls of the master's step loop. Both CSV files have a ``time`` column and one
column per FMI variable; their time columns must be equal (these are the communication points).
The runner initialises the FMU at the first time (parameters set after instantiation, with the
checks of SSP parameter values; the first inputs row during initialisation), then for every row k sets the inputs of row k and calls
``fmi2DoStep(t[k], h[k])`` (``h[k] = t[1] - t[0]`` on a uniform grid ``t[k] = t[0] + k h``,
else ``t[k+1] - t[k]``). The outputs it reads after initialisation and after each
step are compared with the reference rows: a sample passes when
``|value - reference| <= atol + rtol * |reference|``.

Exit status: 0 and a one-line summary when every sample passes; 1 and the worst channel
(name, time, value, reference, error) when one does not; 2 and one line for a bad file, a bad
FMU or an FMU that reports an error (its logged reason is quoted).

:func:`assert_fmu_matches_reference` does the same inside a pytest test.

Other hosts compute their step sizes themselves: fmusim and FMPy's ``simulate_fmu`` pass
``t[k+1] - t[k]`` (``steps="differences"`` reproduces it here), the FMU Compliance Checker adds
``h`` to its time. :func:`compare_result` compares such a host's output file with a reference trace
by the same rule, matching each reference time with the host's nearest communication point.
"""

from __future__ import annotations

import csv
import ctypes
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quav_ftc.cosim.components import Component
from quav_ftc.errors import UserError

DEFAULT_RTOL = 1e-9
DEFAULT_ATOL = 1e-12


class FmuRunError(UserError):
    """The FMU reported an error (or could not be loaded); the message holds its logged reason."""


# ---------------------------------------------------------------------------- traces
@dataclass
class Trace:
    """A CSV trace: the ``time`` column and the named value columns."""
    path: Path
    time: np.ndarray
    columns: dict

    @property
    def names(self) -> list:
        return list(self.columns)


def read_trace(path) -> Trace:
    """Read a trace CSV (header ``time,<name>,...``; one finite number per cell).

    Raises
    ------
    UserError
        Naming the file and the offending line/column.
    """
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except OSError as exc:
        raise UserError(f"{path}: cannot read trace ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise UserError(f"{path}: not a UTF-8 text file") from None
    if not rows or not rows[0]:
        raise UserError(f"{path}: empty trace (expected a header line starting with 'time')")
    header = [name.strip() for name in rows[0]]
    if header[0] != "time":
        raise UserError(f"{path}: line 1: the first column must be 'time', not {header[0]!r}")
    duplicates = sorted({name for name in header if header.count(name) > 1})
    if duplicates:
        raise UserError(f"{path}: line 1: column {duplicates[0]!r} appears more than once")
    values = []
    for line_number, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != len(header):
            raise UserError(f"{path}: line {line_number}: {len(row)} values for {len(header)} columns")
        numbers = []
        for name, cell in zip(header, row):
            try:
                number = float(cell)
            except ValueError:
                raise UserError(f"{path}: line {line_number}, column {name!r}: {cell!r} is not a number") from None
            if not math.isfinite(number):
                raise UserError(f"{path}: line {line_number}, column {name!r}: {cell!r} is not finite")
            numbers.append(number)
        values.append(numbers)
    if not values:
        raise UserError(f"{path}: no data rows")
    data = np.array(values)
    time = data[:, 0]
    steps = np.diff(time)
    if np.any(steps <= 0.0):
        k = int(np.flatnonzero(steps <= 0.0)[0])
        raise UserError(f"{path}: line {k + 3}: time {time[k + 1]!r} does not increase (previous {time[k]!r})")
    return Trace(path, time, {name: data[:, i] for i, name in enumerate(header) if i > 0})


# ---------------------------------------------------------------------------- running the FMU
def write_trace(path, t: np.ndarray, columns: dict, *, quoted: bool = False) -> Path:
    """Write a trace :func:`read_trace` reads: ``time`` and the named columns, 17 significant digits.

    Parameters
    ----------
    path : path-like
    t : numpy.ndarray (N,)
    columns : dict
        FMI variable name -> numpy.ndarray (N,).
    quoted : bool
        Names in double quotes, as the FMI cross-check rules write them.
    """
    names = ["time", *columns]
    lines = [",".join(f'"{name}"' if quoted else name for name in names)]
    data = np.column_stack([t, *columns.values()]) if columns else np.asarray(t)[:, None]
    lines += [",".join(repr(float(v)) for v in row) for row in data]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


#: How :func:`communication_steps` derives the step sizes from the communication points.
STEP_MODES = ("grid", "differences")


def communication_steps(t: np.ndarray, mode: str = "grid") -> np.ndarray:
    """Step sizes between the communication points ``t``.

    Parameters
    ----------
    t : numpy.ndarray (N,)
    mode : {"grid", "differences"}
        ``"grid"`` (the default, what ``quav-ftc fmu-test`` does): on a uniform grid
        ``t[k] = t[0] + k h`` (as a fixed-step master with integer step counting produces it) every
        step is exactly ``h = t[1] - t[0]``, the step the trace was recorded with; otherwise the
        differences. ``"differences"``: always ``t[k+1] - t[k]``, which is what fmusim and FMPy's
        ``simulate_fmu`` pass (one ulp away from ``h`` on most steps of a 1 ms grid).

    Returns
    -------
    numpy.ndarray (N - 1,)
    """
    if mode not in STEP_MODES:
        raise ValueError(f"step mode {mode!r}: choose one of {STEP_MODES}")
    if t.size < 2:
        return np.zeros(0)
    h = t[1] - t[0]
    if mode == "grid" and np.array_equal(t, t[0] + np.arange(t.size) * h):
        return np.full(t.size - 1, h)
    return np.diff(t)


def _step_sizes(t: np.ndarray, steps) -> np.ndarray:
    """``steps`` (a mode of :func:`communication_steps`, or the sizes) as N - 1 positive finite step sizes."""
    if isinstance(steps, str):
        return communication_steps(t, steps)
    sizes = np.asarray(steps, dtype=float)
    if sizes.shape != (max(t.size - 1, 0),) or not np.all(np.isfinite(sizes)) or np.any(sizes <= 0.0):
        raise ValueError(f"step sizes: expected {max(t.size - 1, 0)} positive finite values, got shape {sizes.shape}")
    return sizes


class FmuRunner:
    """One FMU hosted by a :class:`~quav_ftc.cosim.components.Component` for isolated runs on recorded inputs.

    The instance the constructor creates (which checks the file) serves the first :meth:`run`;
    every later run gets a fresh instance, so that no run starts from the state another left.

    Parameters
    ----------
    fmu : path-like
        The .fmu archive.

    Raises
    ------
    UserError
        The file is missing, not a readable FMU, or not an FMI 2.0 co-simulation FMU.
    FmuRunError
        The FMU cannot be instantiated (with its logged reason).
    """
    def __init__(self, fmu):
        self.path = Path(fmu)
        self._component = self._instantiate()
        self._fresh = True
        self.description = self._component.model
        self.variables = self._component.variables

    def _instantiate(self) -> Component:
        try:
            # debug logging off, as a master would run it: the FMU logs its errors either way
            return Component(self.path.stem, self.path, logging_on=False)
        except ValueError as exc:
            raise UserError(str(exc)) from None
        except RuntimeError as exc:
            raise FmuRunError(f"{self.path.name} failed during instantiation: {exc}") from None

    def close(self) -> None:
        self._component.free()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _references(self, names, causality: str, where: str) -> ctypes.Array:
        try:
            return self._component.real_references(names, causality, where)
        except ValueError as exc:
            raise UserError(str(exc)) from None

    def check_columns(self, inputs: Trace, reference: Trace) -> None:
        """Every input column must be a Real input of the FMU, every reference column a Real output."""
        # the names are the header, line 1 of the file (as read_trace names lines)
        self._references(inputs.names, "input", f"{inputs.path}: line 1")
        self._references(reference.names, "output", f"{reference.path}: line 1")

    def run(self, inputs: Trace, outputs: list, parameters: dict | None = None, output_path=None,
            steps="grid") -> np.ndarray:
        """Run the FMU on ``inputs`` and return the ``outputs`` (names) at every trace time, (N, len(outputs)).

        Parameters
        ----------
        inputs : Trace
            Real inputs of the FMU, one row per communication point.
        outputs : list of str
            Real outputs of the FMU to read.
        parameters : dict, optional
            ``{name: value}`` set after instantiation, each read as its variable's type with the
            checks of the SSP parameter values (:meth:`Component.apply_text`).
        output_path : path-like, optional
            Where ``outputs`` come from, for the messages.
        steps : {"grid", "differences"} or array-like (N - 1,), optional
            The step sizes ``h[k]`` of ``fmi2DoStep(t[k], h[k])``: a mode of :func:`communication_steps`
            or the sizes themselves (to reproduce another host's calls, e.g. a master that adds ``h``
            to its time, whose communication points then drift off the grid).

        Raises
        ------
        UserError
            An input, output or parameter the FMU does not have as such, or a value not of its type.
        FmuRunError
            When an FMI call fails; the message quotes the FMU's logged reason and the time.
        """
        if not self._fresh:
            self._component = self._instantiate()
        self._fresh = False
        component = self._component
        try:
            input_refs = self._references(inputs.names, "input", f"{inputs.path}: line 1")
            output_refs = self._references(outputs, "output", f"{output_path}: line 1" if output_path else "outputs")
            try:
                component.apply_text(parameters or {}, self.path.name)
            except ValueError as exc:
                raise UserError(str(exc)) from None
            return self._steps(component, inputs, input_refs, output_refs, _step_sizes(inputs.time, steps))
        finally:
            component.free()

    def _steps(self, component: Component, inputs: Trace, input_refs, output_refs, steps: np.ndarray) -> np.ndarray:
        # the raw calls of the master's step loop (components.py): the FMU is driven as a co-simulation drives it
        t = inputs.time
        n_in, n_out = ctypes.c_size_t(len(input_refs)), ctypes.c_size_t(len(output_refs))
        in_values = (ctypes.c_double * max(1, n_in.value))()
        out_values = (ctypes.c_double * max(1, n_out.value))()
        in_np = np.ctypeslib.as_array(in_values)[:n_in.value]
        out_np = np.ctypeslib.as_array(out_values)[:n_out.value]
        table = np.column_stack(list(inputs.columns.values())) if n_in.value else np.zeros((t.size, 0))
        result = np.empty((t.size, n_out.value))
        handle, t_c, h_c = component.handle, ctypes.c_double(), ctypes.c_double()

        def set_inputs(k):
            if n_in.value:
                in_np[:] = table[k]
                component.check(component.set_real(handle, input_refs, n_in, in_values), "fmi2SetReal")

        def get_outputs(k):
            if n_out.value:
                component.check(component.get_real(handle, output_refs, n_out, out_values), "fmi2GetReal")
                result[k] = out_np

        when = "initialisation"
        try:
            component.fmu.setupExperiment(startTime=float(t[0]))
            component.fmu.enterInitializationMode()
            set_inputs(0)
            component.fmu.exitInitializationMode()
            get_outputs(0)
            for k in range(t.size - 1):
                when = f"the step from t={float(t[k])!r}"
                set_inputs(k)
                t_c.value, h_c.value = t[k], steps[k]
                component.check(component.do_step(handle, t_c, h_c, 1), "fmi2DoStep")
                get_outputs(k + 1)
        except Exception as exc:  # FMPy raises FMICallException, Component.check RuntimeError
            reason = component.last_log() if component.log else str(exc)
            raise FmuRunError(f"{self.path.name} failed during {when}: {reason}") from None
        return result


# ---------------------------------------------------------------------------- comparing
@dataclass
class Comparison:
    """Outcome of comparing an FMU's outputs with a reference trace."""
    passed: bool
    channel: str
    time: float
    value: float
    reference: float
    error: float
    samples: int
    channels: int
    rtol: float
    atol: float

    def summary(self) -> str:
        """One line: what matched, and the worst sample with its numbers (or that every value is exact)."""
        where = (f"worst {self.channel} at t={self.time:.6g}: value {self.value!r}, reference {self.reference!r}, "
                 f"error {self.error:.3g}")
        if not self.passed:
            return f"MISMATCH (rtol={self.rtol:g}, atol={self.atol:g}): {where}"
        matched = f"{self.channels} outputs x {self.samples} samples match (rtol={self.rtol:g}, atol={self.atol:g}); "
        if self.error == 0.0:
            # no worst sample to name: every value equals its reference
            return matched + f"all {self.channels} channels match exactly"
        return matched + where


def compare(outputs: np.ndarray, reference: Trace, rtol: float, atol: float) -> Comparison:
    """Compare ``outputs`` (N, channels; in ``reference.names`` order) with the reference trace."""
    expected = np.column_stack(list(reference.columns.values()))
    error = np.abs(outputs - expected)
    allowed = atol + rtol * np.abs(expected)
    # score <= 1 passes; an exact match scores 0 even with a zero tolerance, a NaN output never passes
    score = np.zeros_like(error)
    np.divide(error, allowed, out=score, where=(error > 0) & (allowed > 0))
    score[(error > 0) & (allowed == 0)] = np.inf
    score[~np.isfinite(error)] = np.inf
    k, j = np.unravel_index(int(np.argmax(score)), score.shape)
    return Comparison(passed=bool(score[k, j] <= 1.0), channel=reference.names[j], time=float(reference.time[k]),
                      value=float(outputs[k, j]), reference=float(expected[k, j]), error=float(error[k, j]),
                      samples=int(expected.shape[0]), channels=int(expected.shape[1]), rtol=rtol, atol=atol)


def aligned_outputs(result: Trace, reference: Trace, time_tolerance: float | None = None) -> np.ndarray:
    """The columns of another host's result trace at the reference's times, (N, channels) in ``reference.names`` order.

    A host's output file (fmusim's ``--output-file``, the Compliance Checker's ``-o``, ...) lists its
    communication points as that host computed them: the Compliance Checker adds the step size to its
    time, so its points drift off the grid by a few ulps. Each reference time is matched with the
    nearest result time; the match must lie within ``time_tolerance``.

    Parameters
    ----------
    result : Trace
        The host's outputs (``time`` and at least every column of ``reference``).
    reference : Trace
    time_tolerance : float, optional
        Largest accepted ``|t_result - t_reference|`` [s]; default a millionth of the shortest
        reference step (1 ns on a 1 ms grid, far below a step and far above the drift of a sum of
        steps).

    Raises
    ------
    UserError
        A reference column the result lacks, or a reference time without a result row (file named).
    """
    missing = [name for name in reference.names if name not in result.columns]
    if missing:
        raise UserError(f"{result.path}: line 1: no column {missing[0]!r} (the reference {reference.path} has it)")
    steps = np.diff(reference.time)
    tolerance = time_tolerance if time_tolerance is not None else (1e-6 * float(steps.min()) if steps.size else 1e-9)
    # the last result row at or before each reference time, or the one after it if that is nearer;
    # of rows with equal times (an event: before and after it) the last, the value after the event
    last = np.clip(np.searchsorted(result.time, reference.time, side="right") - 1, 0, result.time.size - 1)
    following = np.clip(last + 1, 0, result.time.size - 1)
    nearer = np.where(np.abs(result.time[last] - reference.time) <= np.abs(result.time[following] - reference.time),
                      last, following)
    gap = np.abs(result.time[nearer] - reference.time)
    if np.any(gap > tolerance):
        k = int(np.flatnonzero(gap > tolerance)[0])
        raise UserError(f"{result.path}: no row at t={float(reference.time[k])!r} (nearest "
                        f"{float(result.time[nearer[k]])!r}; the reference {reference.path} has that time)")
    return np.column_stack([result.columns[name][nearer] for name in reference.names])


def compare_result(result_csv, reference_csv, *, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
                   time_tolerance: float | None = None) -> Comparison:
    """Compare another host's output file with a reference trace, as :func:`check_fmu` compares FMPy's run.

    For a run of the FMU in fmusim, the Compliance Checker or any tool that writes a CSV with a
    ``time`` column and the variable names (quoted or not): each reference row is matched with
    the result row at its time (:func:`aligned_outputs`), then every sample is compared with
    ``|value - reference| <= atol + rtol |reference|``.

    Raises
    ------
    UserError
        A bad file (:func:`read_trace`), a missing column or time (:func:`aligned_outputs`).
    """
    _check_tolerances(rtol, atol)
    result, reference = read_trace(result_csv), read_trace(reference_csv)
    if not reference.names:
        raise UserError(f"{reference.path}: no output columns to compare")
    return compare(aligned_outputs(result, reference, time_tolerance), reference, rtol, atol)


def _check_tolerances(rtol: float, atol: float) -> None:
    if not (rtol >= 0.0 and atol >= 0.0) or rtol + atol == 0.0:
        raise UserError(f"tolerances must be >= 0 and not both 0, got rtol={rtol!r}, atol={atol!r}")


def check_fmu(fmu, inputs_csv, reference_csv, *, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
              parameters: dict | None = None, steps="grid") -> Comparison:
    """Run ``fmu`` on ``inputs_csv`` and compare with ``reference_csv`` (module docstring).

    ``steps`` is passed to :meth:`FmuRunner.run`: ``"differences"`` makes the steps those of
    fmusim and FMPy's ``simulate_fmu`` (``t[k+1] - t[k]``) instead of the exact grid step.
    """
    _check_tolerances(rtol, atol)
    inputs, reference = read_trace(inputs_csv), read_trace(reference_csv)
    if not reference.names:
        raise UserError(f"{reference.path}: no output columns to compare")
    with FmuRunner(fmu) as runner:
        runner.check_columns(inputs, reference)
        if inputs.time.shape != reference.time.shape or not np.array_equal(inputs.time, reference.time):
            raise UserError(f"{reference.path}: its time column differs from the one of {inputs.path} "
                            f"({reference.time.size} vs {inputs.time.size} rows); both must list the same "
                            "communication points")
        outputs = runner.run(inputs, reference.names, parameters, output_path=reference.path, steps=steps)
    return compare(outputs, reference, rtol, atol)


def assert_fmu_matches_reference(fmu, inputs_csv, reference_csv, *, rtol: float = DEFAULT_RTOL,
                                 atol: float = DEFAULT_ATOL, parameters: dict | None = None,
                                 steps="grid") -> Comparison:
    """pytest helper: :func:`check_fmu`, raising ``AssertionError`` with the worst channel on a mismatch."""
    comparison = check_fmu(fmu, inputs_csv, reference_csv, rtol=rtol, atol=atol, parameters=parameters, steps=steps)
    if not comparison.passed:
        raise AssertionError(f"{Path(fmu).name} vs {Path(reference_csv).name}: {comparison.summary()}")
    return comparison


__all__ = ["assert_fmu_matches_reference", "check_fmu", "compare", "compare_result", "aligned_outputs", "read_trace",
           "write_trace", "FmuRunner", "FmuRunError", "Comparison", "Trace", "communication_steps", "STEP_MODES"]
