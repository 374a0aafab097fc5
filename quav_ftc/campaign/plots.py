"""Campaign plots (PNG), from the results table.

- ``recovery_vs_effectiveness.png``: recovery time versus effectiveness level, one panel per
  channel whose level the campaign varies, one colour per controller; runs that never recovered
  are drawn as crosses on the panel's top edge; runs that did not finish (diverged, failed)
  are counted in the legend.
- ``recovery_boxplots.png``: recovery-time box plots per controller, one panel per success
  channel (runs that never recovered are left out of the boxes and counted in the labels).
- ``success_map.png``: success rate over two parameters (chosen, or the first two numbers the
  campaign varies), one panel per controller, on a grid of cells (a value per cell for a
  parameter with few distinct values, equal-width bins otherwise).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from quav_ftc.campaign.spec import PARAMETER_BY_NAME, CampaignSpec
from quav_ftc.campaign.table import metric_column
from quav_ftc.core.vocabulary import CHANNELS

MAX_CELLS = 8


def _figure(rows: int, columns: int, figsize, layout=None, **subplot_options):
    """A figure and its axes grid, outside pyplot: no backend is selected, nothing is shown or kept.

    (``matplotlib.use("Agg")`` at import would switch a notebook's inline plots off for the whole
    session; a bare :class:`~matplotlib.figure.Figure` renders with Agg when saved.)
    """
    figure = Figure(figsize=figsize, layout=layout)
    return figure, figure.subplots(rows, columns, **subplot_options)


def _controllers(rows: list[dict]) -> list[str]:
    return sorted({row["controller"] for row in rows})


def varied_parameters(rows: list[dict]) -> list[str]:
    """Parameters with more than one value in ``rows``, in table order."""
    return [name for name in PARAMETER_BY_NAME if len({row[name] for row in rows}) > 1]


def plot_recovery_vs_effectiveness(rows: list[dict], path: Path) -> Path | None:
    channels = [c for c in CHANNELS if f"rho_{c}" in varied_parameters(rows)]
    if not channels:
        return None
    columns = min(3, len(channels))
    rows_of_panels = math.ceil(len(channels) / columns)
    fig, axes = _figure(rows_of_panels, columns, figsize=(4.4 * columns, 3.4 * rows_of_panels),
                             squeeze=False)
    for ax in axes.flat[len(channels):]:
        ax.set_visible(False)
    for ax, channel in zip(axes.flat, channels):
        column = metric_column("recovery_time_s", channel)
        finite = [row[column] for row in rows if math.isfinite(row[column])]
        top = max(finite, default=1.0) * 1.1 or 1.0
        for i, controller in enumerate(_controllers(rows)):
            mine = [row for row in rows if row["controller"] == controller]
            color = f"C{i}"
            ok = [r for r in mine if r["status"] == "ok" and math.isfinite(r[column])]
            never = [r for r in mine if r["status"] == "ok" and math.isinf(r[column])]
            not_finished = sum(r["status"] != "ok" for r in mine)
            ax.scatter([r[f"rho_{channel}"] for r in ok], [r[column] for r in ok], s=12,
                       color=color, label=f"{controller} ({not_finished} not finished)")
            ax.scatter([r[f"rho_{channel}"] for r in never], [top] * len(never), marker="x",
                       color=color)
        ax.set_xlabel(f"rho_{channel}")
        ax.set_ylabel(f"recovery time {channel} [s]")
        ax.set_title(f"{channel} (x on top: never recovered)", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def plot_recovery_boxplots(rows: list[dict], spec: CampaignSpec, path: Path) -> Path | None:
    channels = spec.success.channels
    controllers = _controllers(rows)
    fig, axes = _figure(1, len(channels), figsize=(3.2 * len(channels), 3.6), squeeze=False)
    drew = False
    for ax, channel in zip(axes[0], channels):
        column = metric_column("recovery_time_s", channel)
        data, labels = [], []
        for controller in controllers:
            values = [r[column] for r in rows if r["controller"] == controller and r["status"] == "ok"
                      and not math.isnan(r[column])]
            finite = [v for v in values if math.isfinite(v)]
            data.append(finite)
            labels.append(f"{controller}\n(never {len(values) - len(finite)})")
            drew = drew or bool(finite)
        ax.boxplot([d if d else [math.nan] for d in data], tick_labels=labels)
        ax.set_title(f"recovery time {channel} [s]", fontsize=9)
        ax.tick_params(axis="x", labelsize=7)
        ax.grid(alpha=0.3)
    if not drew:
        return None
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _axis(values: list) -> tuple[list, np.ndarray, list[str]]:
    """Cell index per value, cell edges and tick labels for one parameter of the map."""
    distinct = sorted(set(values), key=lambda v: (isinstance(v, str), v))
    if len(distinct) <= MAX_CELLS or isinstance(values[0], str):
        index = {v: i for i, v in enumerate(distinct)}
        labels = [v if isinstance(v, str) else f"{v:.3g}" for v in distinct]
        return [index[v] for v in values], np.arange(len(distinct) + 1) - 0.5, labels
    low, high = min(values), max(values)
    edges = np.linspace(low, high, MAX_CELLS + 1)
    cells = [min(int(np.searchsorted(edges, v, side="right")) - 1, MAX_CELLS - 1) for v in values]
    return cells, np.arange(MAX_CELLS + 1) - 0.5, [f"{(a + b) / 2:.3g}" for a, b in zip(edges, edges[1:])]


def default_map_parameters(rows: list[dict]) -> tuple[str, str] | None:
    numbers = [n for n in varied_parameters(rows) if not PARAMETER_BY_NAME[n].is_text]
    varied = [n for n in varied_parameters(rows) if n != "controller"]
    choice = numbers[:2] if len(numbers) >= 2 else varied[:2]
    return tuple(choice) if len(choice) == 2 else None


def plot_success_map(rows: list[dict], parameters: tuple[str, str] | None, path: Path) -> Path | None:
    parameters = parameters or default_map_parameters(rows)
    if parameters is None:
        return None
    px, py = parameters
    controllers = _controllers(rows)
    cx, ex, lx = _axis([r[px] for r in rows])
    cy, ey, ly = _axis([r[py] for r in rows])
    fig, axes = _figure(1, len(controllers), figsize=(4.4 * len(controllers), 3.8), squeeze=False,
                             layout="constrained")
    for ax, controller in zip(axes[0], controllers):
        success = np.zeros((len(ey) - 1, len(ex) - 1))
        count = np.zeros_like(success)
        for row, i, j in zip(rows, cx, cy):
            if row["controller"] == controller:
                count[j, i] += 1
                success[j, i] += row["success"]
        with np.errstate(invalid="ignore"):
            rate = np.where(count > 0, success / np.maximum(count, 1), np.nan)
        mesh = ax.pcolormesh(ex, ey, rate, vmin=0.0, vmax=1.0, cmap="RdYlGn")
        ax.set_xticks(range(len(lx)), lx, rotation=45, fontsize=7)
        ax.set_yticks(range(len(ly)), ly, fontsize=7)
        ax.set_xlabel(px)
        ax.set_ylabel(py)
        ax.set_title(f"{controller}: success rate", fontsize=9)
    fig.colorbar(mesh, ax=axes[0].tolist(), shrink=0.8)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path


def write_plots(rows: list[dict], spec: CampaignSpec, out_dir: Path,
                success_map: tuple[str, str] | None = None) -> list[Path]:
    """Write the campaign's PNG plots into ``out_dir``; returns those written (a plot without
    data, e.g. no effectiveness level varied, is skipped)."""
    out_dir = Path(out_dir)
    if not rows:
        return []
    written = [
        plot_recovery_vs_effectiveness(rows, out_dir / "recovery_vs_effectiveness.png"),
        plot_recovery_boxplots(rows, spec, out_dir / "recovery_boxplots.png"),
        plot_success_map(rows, tuple(success_map) if success_map else None, out_dir / "success_map.png"),
    ]
    return [p for p in written if p is not None]
