"""PNG plots of ``quav-ftc analyze``: Bode and Nyquist of the loop gains, equivalent bandwidths
and margins against the error amplitude, and the finite-difference study of control.linearize.

Every plot is drawn on its own :class:`matplotlib.figure.Figure` (python-control's plots on its
axes), outside pyplot: importing this module selects no backend, so a notebook's inline plots stay
on, and saving renders with Agg.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import control
import numpy as np
from matplotlib.figure import Figure

BODE_OMEGA = np.logspace(-2, 4, 600)
#: One channel per distinct plant: Y and Z have X's drag KF/M, phi has theta's (J1 = J2).
PLOTTED_CHANNELS = ("X", "theta", "psi")


def _plotted(loops: dict, result: dict) -> list[tuple[str, object]]:
    """The baseline and the first reading's designs: the set drawn in Bode and Nyquist plots."""
    first = "@" + next(iter(result["settings"]["readings"]))
    return [(name, loop) for name, loop in loops.items()
            if name == "ladrc_baseline" or name.endswith(first)]


def _figure(rows: int = 1, columns: int = 1, figsize=(7, 4.5), **subplot_options):
    """A figure outside pyplot and its axes (one, or a grid)."""
    figure = Figure(figsize=figsize)
    return figure, figure.subplots(rows, columns, **subplot_options)


def plot_bode(channel: str, loops: list, path: Path) -> Path:
    figure, axes = _figure(2, 1, figsize=(8, 6), squeeze=False)
    control.bode_plot([loop for _, loop in loops], BODE_OMEGA, ax=axes, label=[n for n, _ in loops])
    figure.suptitle(f"Loop gain L = P C, channel {channel}")  # python-control titles only figures it made
    figure.savefig(path, dpi=90)
    return path


def plot_nyquist(channel: str, loops: list, path: Path) -> Path:
    with warnings.catch_warnings():
        # The linearised controller's integrator sits at +-1e-7 rather than 0 (finite
        # differences); python-control then warns that its encirclement count is off.
        warnings.simplefilter("ignore", UserWarning)
        response = control.nyquist_response([loop for _, loop in loops])
    figure, ax = _figure(figsize=(7, 6))
    control.nyquist_plot(response, ax=ax, label=[n for n, _ in loops])
    figure.suptitle(f"Nyquist of L = P C, channel {channel}")  # python-control titles only figures it made
    figure.savefig(path, dpi=90)
    return path


def plot_equivalent_bandwidths(result: dict, path: Path) -> Path:
    """wo_eq, wc_eq and the closed loop's -3 dB bandwidth against the error amplitude (channel X)."""
    sweep = result["channels"]["X"]["equivalent_vs_amplitude"]
    x = np.array(sweep["amplitude"])
    fig, ax = _figure(figsize=(7, 4.5))
    ax.loglog(x, sweep["wo_eq"], "o-", label="observer wo_eq = 3 l3/l2")
    ax.loglog(x, sweep["wc_eq"], "s-", label="controller wc_eq = 2 kp/kd")
    for name in result["settings"]["readings"]:
        bw = [np.nan if b is None else b for b in sweep[name]["bandwidth_rad_s"]]
        ax.loglog(x, bw, "--", label=f"closed-loop -3 dB bandwidth ({name})")
    limit = result["channels"]["X"]["designs"]
    first = next(iter(result["settings"]["readings"]))
    eq = limit[f"ft_linear_limit@{first}"]["equivalent_bandwidths"]
    ax.axhline(eq["wo"], color="C0", lw=0.8, ls=":", label="linear limit wo_eq")
    ax.axhline(eq["wc"], color="C1", lw=0.8, ls=":", label="linear limit wc_eq")
    ax.set_xlabel("error amplitude X (describing function)")
    ax.set_ylabel("rad/s")
    ax.set_title("Fixed-time design: equivalent LADRC bandwidths vs error amplitude")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


def plot_margins(result: dict, path: Path) -> Path:
    """Phase and disk margins and the slowest pole against the amplitude, per reading (channel X)."""
    sweep = result["channels"]["X"]["equivalent_vs_amplitude"]
    x = np.array(sweep["amplitude"])
    fig, axes = _figure(3, 1, figsize=(7, 8), sharex=True)
    for name in result["settings"]["readings"]:
        s = sweep[name]
        axes[0].semilogx(x, [np.nan if v is None else v for v in s["phase_margin_deg"]], "o-", label=name)
        axes[1].semilogx(x, [np.nan if v is None else v for v in s["disk_margin"]], "o-", label=name)
        slowest = [max(p[0] for p in poles) for poles in s["poles"]]
        axes[2].semilogx(x, slowest, "o-", label=name)
    axes[0].set_ylabel("phase margin [deg]")
    axes[1].set_ylabel("disk margin alpha")
    axes[2].set_ylabel("slowest pole, real part")
    axes[2].set_xlabel("error amplitude X (describing function)")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title("Describing-function loop of the fixed-time design, channel X")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


def plot_eps_study(result: dict, path: Path) -> Path:
    """Gains read off control.linearize against its finite-difference step."""
    study = result["eps_study"]
    fig, axes = _figure(1, 2, figsize=(10, 4.2))
    nonzero = study["nonzero_error"]
    axes[0].loglog(nonzero["eps"], nonzero["max_relative_gain_error"], "o-")
    axes[0].set_xlabel("finite-difference step eps")
    axes[0].set_ylabel("max relative gain error vs exact Jacobian")
    point = nonzero["operating_point"]
    axes[0].set_title(f"x1 = {point['tracking_error']:g}, x2 = {point['rate_error']:g}, "
                      f"E1 = {point['observer_error']:g} (reading {study['reading']})", fontsize=9)
    zero = study["zero_error"]
    for key in ("l1", "l2", "l3", "kd"):
        axes[1].loglog(zero["eps"], [g[key] for g in zero["gains"]], "o-", label=key)
    axes[1].set_xlabel("finite-difference step eps")
    axes[1].set_ylabel("gain from control.linearize")
    axes[1].set_title("E1 = 0 and x2 = 0: the slope is infinite, the result is eps^(a-1)", fontsize=9)
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    return path


def plot_time_domain(traces: dict, channel: str, path: Path) -> Path:
    """Simulated responses against their linear predictions, one panel per (controller, preset, step)."""
    keys = sorted(traces, key=lambda k: (k[2], k[0], k[1]))
    columns = sorted({k[2] for k in keys})
    rows = [k for k in keys if k[2] == columns[0]]
    fig, axes = _figure(len(rows), len(columns), figsize=(5 * len(columns), 2.6 * len(rows)),
                             squeeze=False, sharex=True)
    for j, step in enumerate(columns):
        for i, key in enumerate(k for k in keys if k[2] == step):
            t, simulated, predicted = traces[key]
            ax = axes[i, j]
            ax.plot(t, simulated / step, "k", lw=1.5, label=f"simulated {key[0]} ({key[1]})")
            for label, y in predicted.items():
                ax.plot(t, y / step, "--", lw=1, label=label)
            ax.set_title(f"{key[0]} / {key[1]}, step {step:g}", fontsize=9)
            ax.set_ylabel(f"{channel} / step")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    return path


def write_plots(result: dict, loops: dict, out: Path, traces: dict | None = None) -> list[Path]:
    """Every PNG of the report into ``out``; ``loops`` and ``traces`` as filled by :func:`report.analyse`."""
    paths = []
    for channel in PLOTTED_CHANNELS:
        plotted = _plotted(loops[channel], result)
        paths.append(plot_bode(channel, plotted, out / f"bode_{channel}.png"))
        paths.append(plot_nyquist(channel, plotted, out / f"nyquist_{channel}.png"))
    paths.append(plot_equivalent_bandwidths(result, out / "equivalent_bandwidth_vs_amplitude.png"))
    paths.append(plot_margins(result, out / "margins_vs_amplitude.png"))
    paths.append(plot_eps_study(result, out / "linearize_eps.png"))
    if traces:
        channel = result["time_domain"]["channel"]
        paths.append(plot_time_domain(traces, channel, out / f"time_domain_{channel}.png"))
    return paths
