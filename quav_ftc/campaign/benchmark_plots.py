"""The fault benchmark's plot: ``recovery_vs_severity.png``.

One panel per campaign x fault type whose severity varies and matters (not ``float`` or ``loss``:
their thrust is 0 whatever the severity), one line per controller: the recovery rate
(:func:`~.benchmark.recovered`) in :data:`SEVERITY_BINS` equal-width severity bins, drawn at the bins'
centres (each controller shifted by a few percent of a bin, so equal rates stay visible) with their
Wilson 95 % intervals as error bars; the controller's run count is in the legend. Rendered with
Agg through a bare Figure (:func:`quav_ftc.campaign.plots._figure` explains why).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from quav_ftc.campaign.benchmark import fault_type, recovered, severity, wilson_interval
from quav_ftc.campaign.plots import _figure

SEVERITY_BINS = 5
#: Fault types whose severity does not act (zero thrust whatever it is).
_SEVERITY_FREE = ("rotor float", "rotor loss")
#: The severity axis of each fault kind (the fault type's first two words).
_SEVERITY_LABELS = {"rotor effectiveness": "severity = 1 - effectiveness", "rotor stuck":
                    "severity = 1 - stuck thrust / hover thrust", "sensor bias": "bias [SI unit of the state]",
                    "sensor drift": "drift [unit/s]", "sensor noise": "noise density [unit/sqrt(Hz)]",
                    "sensor delay": "delay [samples]", "sensor frozen": "frozen for [s]"}
PLOT_NAME = "recovery_vs_severity.png"


def _panels(tables: dict) -> list:
    panels = []
    for campaign, rows in tables.items():
        flights = [row for row in rows if row["status"] != "failed" and not math.isnan(row["crashed"])]
        for kind in sorted({fault_type(row) for row in flights}):
            mine = [row for row in flights if fault_type(row) == kind]
            if kind not in _SEVERITY_FREE and len({severity(row) for row in mine}) > 1:
                panels.append((campaign, kind, mine))
    return panels


def write_benchmark_plot(tables: dict, out: Path) -> Path | None:
    """Write the plot into ``out``; None when no fault type varies in severity."""
    panels = _panels(tables)
    if not panels:
        return None
    columns = min(3, len(panels))
    rows_of_panels = math.ceil(len(panels) / columns)
    figure, axes = _figure(rows_of_panels, columns, (5 * columns, 3.6 * rows_of_panels), layout="constrained",
                           squeeze=False)
    for ax in axes.ravel()[len(panels):]:
        ax.set_visible(False)
    for ax, (campaign, kind, rows) in zip(axes.ravel(), panels):
        values = np.array([severity(row) for row in rows])
        edges = np.linspace(values.min(), values.max(), SEVERITY_BINS + 1)
        centres = 0.5 * (edges[:-1] + edges[1:])
        controllers = sorted({row["controller"] for row in rows})
        shift = 0.06 * (edges[1] - edges[0])
        for offset, controller in enumerate(controllers):
            mine = [row for row in rows if row["controller"] == controller]
            sev = np.array([severity(row) for row in mine])
            ok = np.array([recovered(row) for row in mine])
            which = np.clip(np.searchsorted(edges, sev, side="right") - 1, 0, SEVERITY_BINS - 1)
            rate, low, high = [], [], []
            for b in range(SEVERITY_BINS):
                n, k = int(np.sum(which == b)), int(np.sum(ok[which == b]))
                lo, hi = wilson_interval(k, n)
                rate.append(k / n if n else math.nan)
                low.append(lo)
                high.append(hi)
            rate, low, high = np.array(rate), np.array(low), np.array(high)
            # Clipped at 0: a bound can differ from the rate by a rounding error on the wrong side.
            errors = [np.maximum(rate - low, 0.0), np.maximum(high - rate, 0.0)]
            ax.errorbar(centres + (offset - (len(controllers) - 1) / 2) * shift, rate, yerr=errors,
                        marker="o", capsize=3,
                        label=f"{controller} ({len(mine)} runs)")
        ax.set_title(f"{campaign}: {kind}", fontsize=10)
        ax.set_xlabel(_SEVERITY_LABELS.get(" ".join(kind.split()[:2]), "severity"))
        ax.set_ylabel("recovery rate")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    path = out / PLOT_NAME
    figure.savefig(path, dpi=110)
    return path
