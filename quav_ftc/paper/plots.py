"""Figures of the main job, equivalent to the paper's Figures 3-24, plus control, fault and ESO views.

Every function draws on its own :class:`matplotlib.figure.Figure` (no pyplot state), so figures can
be made in worker processes. Positions are drawn in m, angles in degrees. In every comparison the
three controllers are overlaid and the reference is dashed.

File names (``write_figures``) carry the paper's figure numbers:

- ``fig03..06_disturbance_{X,Y,Z,psi}.png``: eq. (37) per channel;
- ``fig07_constant_trajectory.png`` / ``fig16_time_varying_trajectory.png``: 3-D flight paths;
- ``fig08..11_constant_response_{X,Y,Z,psi}.png`` / ``fig17..20_time_varying_response_*``;
- ``fig12..15_constant_error_{X,Y,Z,psi}.png`` / ``fig21..24_time_varying_error_*``;
- without a paper number: ``none_*`` (the same for the no-fault run), ``{case}_control.png`` (applied
  virtual controls), ``{case}_effectiveness.png`` (rho), ``{case}_eso_error.png`` (Z3 minus the true
  total disturbance), and ``discretisation_{controller}_U.png`` when two discretisations are compared.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from quav_ftc.core.result import SimulationResult
from quav_ftc.core.vocabulary import ATTITUDE_CHANNELS, CHANNELS, CONTROL_NAMES, REFERENCE_CHANNELS

CONTROLLER_LABELS = {"adrc": "ADRC", "cc1": "Composite Controller 1", "cc2": "Composite Controller 2"}
CONTROLLER_STYLES = {"adrc": {"color": "tab:blue"}, "cc1": {"color": "tab:green"}, "cc2": {"color": "tab:red"}}
#: Paper figure number of the first figure of each block, per fault case.
PAPER_FIGURES = {
    "constant": {"trajectory": 7, "response": 8, "error": 12},
    "time_varying": {"trajectory": 16, "response": 17, "error": 21},
}
FIRST_DISTURBANCE_FIGURE = 3
CASE_TITLES = {
    "none": "no actuator fault",
    "constant": "actuator constant fault",
    "time_varying": "actuator time-varying fault",
}
_DPI = 110


def _unit(channel: str) -> tuple[float, str]:
    """Scale from SI and unit label for drawing ``channel``."""
    return (180.0 / math.pi, "deg") if channel in ATTITUDE_CHANNELS else (1.0, "m")


def _channel_label(channel: str) -> str:
    return {"theta": "pitch theta", "phi": "roll phi", "psi": "yaw psi"}.get(channel, f"position {channel}")


def _save(figure: Figure, path: Path) -> Path:
    figure.tight_layout()
    figure.savefig(path, dpi=_DPI)
    return path


def _new_axes(title: str, xlabel: str, ylabel: str, size=(7.0, 3.6)):
    figure = Figure(figsize=size)
    axes = figure.add_subplot()
    axes.set_title(title, fontsize=10)
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    axes.grid(True, alpha=0.3)
    return figure, axes


def _label(controller: str, result: SimulationResult) -> str:
    label = CONTROLLER_LABELS.get(controller, controller)
    if result.status != "ok":
        label += f" (diverged at {result.t[-1]:.2f} s)" if result.t.size else " (diverged at the start)"
    return label


#: Time series longer than twice this are drawn as per-bin min/max envelopes (see :func:`_envelope`).
ENVELOPE_BINS = 1500


def _envelope(t: np.ndarray, y: np.ndarray, bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` reduced to each bin's minimum and maximum, in that order, for drawing.

    At figure resolution (a bin is under a pixel wide) this draws the same picture as every sample,
    a period-2 chattering band included, but in milliseconds instead of seconds.
    """
    if t.size <= 2 * bins:
        return t, y
    starts = np.linspace(0, t.size, bins, endpoint=False).astype(int)
    low, high = np.minimum.reduceat(y, starts), np.maximum.reduceat(y, starts)
    ends = np.append(starts[1:], t.size) - 1
    times = np.column_stack([t[starts], 0.5 * (t[starts] + t[ends])]).ravel()
    return times, np.column_stack([low, high]).ravel()


def _fit_y_to(axes, signals) -> None:
    """Scale the y axis to ``signals`` (the finished runs), so that a diverged run cannot flatten them."""
    finite = [x[np.isfinite(x)] for x in signals]
    finite = [x for x in finite if x.size]
    if not finite:
        return
    low, high = min(float(x.min()) for x in finite), max(float(x.max()) for x in finite)
    margin = 0.05 * (high - low) if high > low else max(abs(high), 1e-9) * 0.05
    axes.set_ylim(low - margin, high + margin)


def plot_disturbance(scenario, channel: str, path: Path) -> Path:
    """One channel's external disturbance F over the scenario (paper Figures 3-6)."""
    t = np.linspace(0.0, scenario.duration, 20001)
    force = scenario.disturbance_trace(t)[:, CHANNELS.index(channel)]
    figure, axes = _new_axes(f"Disturbance in the {_channel_label(channel)} channel", "t [s]", f"F_{channel}")
    axes.plot(t, force, color="k", linewidth=1.0)
    return _save(figure, path)


def plot_trajectory(results: dict, fault_case: str, path: Path) -> Path:
    """3-D flight paths of every controller and the dashed reference (paper Figures 7 and 16)."""
    figure = Figure(figsize=(6.4, 5.6))
    axes = figure.add_subplot(projection="3d")
    reference = max(results.values(), key=lambda r: r.t.size).reference
    reference = reference[:: max(1, reference.shape[0] // 5000)]
    axes.plot(reference[:, 0], reference[:, 1], reference[:, 2], "k--", linewidth=1.0, label="reference")
    for controller, result in results.items():
        # at most ~5000 evenly spaced samples: the path is smooth at that scale and draws 10x faster
        stride = max(1, result.t.size // 5000)
        path_xyz = result.state[::stride, :3]
        axes.plot(path_xyz[:, 0], path_xyz[:, 1], path_xyz[:, 2], linewidth=0.9,
                  label=_label(controller, result), **CONTROLLER_STYLES.get(controller, {}))
    finished = [r.state[:, :3] for r in results.values() if r.status == "ok"] + [reference[:, :3]]
    points = np.vstack(finished)
    if points.size:  # every run diverged at its first sample: nothing to scale to
        low, high = points.min(axis=0), points.max(axis=0)
        margin = 0.05 * np.maximum(high - low, 1e-6)
        axes.set_xlim(low[0] - margin[0], high[0] + margin[0])
        axes.set_ylim(low[1] - margin[1], high[1] + margin[1])
        axes.set_zlim(low[2] - margin[2], high[2] + margin[2])
    axes.set_xlabel("X [m]")
    axes.set_ylabel("Y [m]")
    axes.set_zlabel("Z [m]")
    axes.set_title(f"Flight trajectories, {CASE_TITLES.get(fault_case, fault_case)} and disturbance", fontsize=10)
    axes.legend(fontsize=8, loc="upper left")
    return _save(figure, path)


def plot_response(results: dict, fault_case: str, channel: str, path: Path) -> Path:
    """One channel's output of every controller against the dashed reference (Figures 8-11, 17-20)."""
    scale, unit = _unit(channel)
    index = CHANNELS.index(channel)
    figure, axes = _new_axes(
        f"Response of {_channel_label(channel)}, {CASE_TITLES.get(fault_case, fault_case)} and disturbance",
        "t [s]", f"{channel} [{unit}]",
    )
    for controller, result in results.items():
        axes.plot(*_envelope(result.t, scale * result.state[:, index]), linewidth=0.9,
                  label=_label(controller, result), **CONTROLLER_STYLES.get(controller, {}))
    longest = max(results.values(), key=lambda r: r.t.size)
    axes.plot(*_envelope(longest.t, scale * longest.reference[:, index]), "k--", linewidth=1.0, label="reference")
    _fit_y_to(axes, [scale * r.state[:, index] for r in results.values() if r.status == "ok"]
              + [scale * longest.reference[:, index]])
    axes.legend(fontsize=8)
    return _save(figure, path)


def plot_error(results: dict, fault_case: str, channel: str, path: Path, zoom_from: float = 5.0) -> Path:
    """One channel's tracking error y - y_d of every controller (Figures 12-15, 21-24).

    The upper panel shows the whole run, the lower one ``t >= zoom_from`` on its own scale (the
    initial offset would otherwise hide the errors under disturbance and fault).
    """
    scale, unit = _unit(channel)
    figure = Figure(figsize=(7.0, 5.6))
    for row in range(2):
        axes = figure.add_subplot(2, 1, row + 1)
        shown = []
        for controller, result in results.items():
            keep = slice(None) if row == 0 else result.t >= zoom_from
            error = scale * result.channel_error(channel)[keep]
            axes.plot(*_envelope(result.t[keep], error), linewidth=0.9, label=_label(controller, result),
                      **CONTROLLER_STYLES.get(controller, {}))
            if result.status == "ok":
                shown.append(error)
        axes.axhline(0.0, color="k", linestyle="--", linewidth=0.8)
        _fit_y_to(axes, shown)
        axes.grid(True, alpha=0.3)
        axes.set_ylabel(f"e_{channel} [{unit}]")
        if row == 0:
            axes.set_title(f"Tracking error of {_channel_label(channel)}, "
                           f"{CASE_TITLES.get(fault_case, fault_case)} and disturbance", fontsize=10)
            axes.legend(fontsize=8)
        else:
            axes.set_title(f"from t = {zoom_from:g} s", fontsize=9)
            axes.set_xlabel("t [s]")
    return _save(figure, path)


def _plot_per_channel(results: dict, signal, ylabel: str, title: str, path: Path, fit_from: float = 1.0) -> Path:
    """One panel per tracked channel, every controller's ``signal(result, channel)`` overlaid.

    The y axes are fitted to ``t >= fit_from``: the first samples' kick would flatten the rest.
    """
    figure = Figure(figsize=(8.0, 7.0))
    for row, channel in enumerate(REFERENCE_CHANNELS):
        axes = figure.add_subplot(len(REFERENCE_CHANNELS), 1, row + 1)
        for controller, result in results.items():
            axes.plot(*_envelope(result.t, signal(result, channel)), linewidth=0.6, label=_label(controller, result),
                      **CONTROLLER_STYLES.get(controller, {}))
        _fit_y_to(axes, [signal(r, channel)[r.t >= fit_from] for r in results.values() if r.status == "ok"])
        axes.set_ylabel(ylabel.format(channel=channel))
        axes.grid(True, alpha=0.3)
        if row == 0:
            axes.set_title(f"{title} (y axes fitted to t >= {fit_from:g} s)", fontsize=10)
            axes.legend(fontsize=7)
    axes.set_xlabel("t [s]")
    return _save(figure, path)


def _applied_control(result: SimulationResult, channel: str):
    return result.control[:, CONTROL_NAMES.index(f"U_{channel}")]


def _eso_error(result: SimulationResult, channel: str):
    index = CHANNELS.index(channel)
    return result.eso[:, index, 2] - result.total_disturbance[:, index]


def plot_controls(results: dict, fault_case: str, path: Path) -> Path:
    """Applied virtual controls U_X, U_Y, U_Z, U_psi of every controller (chattering shows here)."""
    title = f"Applied controls, {CASE_TITLES.get(fault_case, fault_case)}"
    return _plot_per_channel(results, _applied_control, "U_{channel}", title, path)


def plot_eso_error(results: dict, fault_case: str, path: Path) -> Path:
    """Z3 minus the true total disturbance, per tracked channel and controller."""
    title = f"ESO total-disturbance estimation error, {CASE_TITLES.get(fault_case, fault_case)}"
    return _plot_per_channel(results, _eso_error, "Z3 error {channel}", title, path)


def plot_effectiveness(scenario, path: Path) -> Path:
    """The actuator effectiveness rho_i of the scenario."""
    t = np.linspace(0.0, scenario.duration, 20001)
    rho = scenario.effectiveness_trace(t)
    figure, axes = _new_axes(f"Actuator effectiveness, {scenario.name}", "t [s]", "rho")
    for index, channel in enumerate(CHANNELS):
        axes.plot(t, rho[:, index], linewidth=1.0, label=channel)
    axes.set_ylim(-0.05, 1.05)
    axes.legend(fontsize=8, ncol=6)
    return _save(figure, path)


def plot_discretisation(
    results: dict, controller: str, path: Path, window: tuple[float, float] = (24.99, 25.03), fit_from: float = 1.0,
) -> Path:
    """Applied controls of one controller under two (or more) discretisations, side by side.

    ``results`` maps a discretisation label to its run. The left column shows the whole run with
    the y axis fitted to ``t >= fit_from`` (the initial kick would flatten the rest); the right one
    shows ``window`` [s] (by default around the 25 s fault onset) sample by sample, with markers,
    where a period-2 oscillation of the explicit sampling shows.
    """
    figure = Figure(figsize=(10.0, 7.5))
    for row, channel in enumerate(REFERENCE_CHANNELS):
        column = CONTROL_NAMES.index(f"U_{channel}")
        for side in range(2):
            axes = figure.add_subplot(len(REFERENCE_CHANNELS), 2, 2 * row + side + 1)
            shown = []
            for label, result in results.items():
                if side == 0:
                    keep, style = slice(None), {}
                    shown.append(result.control[result.t >= fit_from, column])
                else:
                    keep, style = (result.t >= window[0]) & (result.t <= window[1]), {"marker": ".", "markersize": 2}
                    shown.append(result.control[keep, column])
                axes.plot(*_envelope(result.t[keep], result.control[keep, column]), linewidth=0.6, label=label,
                          **style)
            _fit_y_to(axes, shown)
            axes.grid(True, alpha=0.3)
            axes.xaxis.set_major_locator(MaxNLocator(5))
            if side == 0:
                axes.set_ylabel(f"U_{channel}")
            if row == 0:
                span = f"whole run (y fitted to t >= {fit_from:g} s)" if side == 0 else f"{window[0]:g}-{window[1]:g} s"
                axes.set_title(f"{CONTROLLER_LABELS.get(controller, controller)}: applied U, {span}", fontsize=9)
                axes.legend(fontsize=7)
            if row == len(REFERENCE_CHANNELS) - 1:
                axes.set_xlabel("t [s]")
    return _save(figure, path)


def figure_batches(scenarios: dict, runs: dict, out_dir: Path) -> list[list[tuple]]:
    """The figures of one reproduction as batches of ``(function, args)`` jobs, one batch per fault case.

    A batch shares its runs, so sending it to a worker process pickles them once (see :func:`draw`).

    Parameters
    ----------
    scenarios : dict
        fault case -> scenario.
    runs : dict
        fault case -> {controller: SimulationResult}.
    out_dir : Path
        Folder the PNG files go to.
    """
    disturbed = next(iter(scenarios.values()))
    batches = [[
        (plot_disturbance, (disturbed, channel, out_dir / f"fig{FIRST_DISTURBANCE_FIGURE + offset:02d}_disturbance_{channel}.png"))
        for offset, channel in enumerate(REFERENCE_CHANNELS)
    ]]
    for case, results in runs.items():
        numbers = PAPER_FIGURES.get(case)

        def name(kind, offset=0, channel=""):
            prefix = f"fig{numbers[kind] + offset:02d}_" if numbers else ""
            return out_dir / f"{prefix}{case}_{kind}{'_' + channel if channel else ''}.png"

        batch = [(plot_trajectory, (results, case, name("trajectory")))]
        for offset, channel in enumerate(REFERENCE_CHANNELS):
            batch.append((plot_response, (results, case, channel, name("response", offset, channel))))
            batch.append((plot_error, (results, case, channel, name("error", offset, channel))))
        batch.append((plot_controls, (results, case, out_dir / f"{case}_control.png")))
        batch.append((plot_eso_error, (results, case, out_dir / f"{case}_eso_error.png")))
        if math.isfinite(scenarios[case].fault_onset):
            batch.append((plot_effectiveness, (scenarios[case], out_dir / f"{case}_effectiveness.png")))
        batches.append(batch)
    return batches


def draw(batch: list[tuple]) -> list[Path]:
    """Run a batch of ``(function, args)`` figure jobs; returns the files written."""
    return [function(*args) for function, args in batch]
