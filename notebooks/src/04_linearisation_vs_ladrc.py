# %% [markdown]
# # 04 - The fixed-time design, linearised, beside the classic linear ADRC
#
# Each channel is a double integrator with drag, `y'' = b u - a y' + f`. The classic linear ADRC (LADRC) is
# designed by bandwidth parameterisation (observer bandwidth `wo`, controller bandwidth `wc`, input gain `b0`)
# and is a linear system: python-control gives its loop gain, margins, bandwidth and poles. The paper's design
# (fixed-time ESO eq. 11 + fixed-time feedback eq. 15) is not linear; `quav_ftc.analysis` linearises it three
# ways and builds a fair LADRC counterpart:
#
# | design | what it is |
# |---|---|
# | `ladrc_baseline` | the linear part of the ADRC baseline used in the simulations |
# | `ft_linear_limit@R` | (a) the linear limit of the fixed-time design, A = B = eta = 1 |
# | `ft_describing@R` | (b) describing-function gains of `[[x]]^a` at the error amplitude `MATCH_AMPLITUDE` |
# | `ft_tangent@R` | (c) `control.linearize` of the nonlinear channel about an operating point with non-zero error |
# | `ladrc_matched@R` | the LADRC whose bandwidths equal (b)'s equivalent bandwidths |
#
# `R` is a reading of the paper (a core preset: how B0 enters; quav_ftc/analysis/designs.py). The command
# `quav-ftc analyze --out results/analysis` writes the same numbers and plots to files.
#
# **Parameters**: `QUICK` (one reading, a coarse amplitude sweep, three finite-difference steps: for the test
# suite), `MATCH_AMPLITUDE` the error amplitude of (b) and of the matched LADRC, `OUT` the folder for the plots
# (`None`: a new temporary folder).

# %% tags=["parameters"]
QUICK = False
MATCH_AMPLITUDE = 0.01
OUT = None

# %%
import tempfile
from pathlib import Path

import numpy as np
from IPython.display import Image, Markdown, display

from quav_ftc.analysis.designs import DEFAULT_READINGS, DesignSettings
from quav_ftc.analysis.loop import analyse_loop, channel_plant
from quav_ftc.analysis.plots import write_plots
from quav_ftc.analysis.report import AMPLITUDES, EPS_VALUES, analyse, markdown_report, markdown_table, table_rows

out = Path(OUT) if OUT is not None else Path(tempfile.mkdtemp(prefix="quav-notebook04-"))
out.mkdir(parents=True, exist_ok=True)
readings = DEFAULT_READINGS[:1] if QUICK else DEFAULT_READINGS
amplitudes = np.logspace(-4, 0, 4) if QUICK else AMPLITUDES
eps_values = np.logspace(-10, -2, 3) if QUICK else EPS_VALUES
settings = DesignSettings(readings=readings, match_amplitude=MATCH_AMPLITUDE)
print(f"readings {readings}, {amplitudes.size} amplitudes, {eps_values.size} eps values")

# %% [markdown]
# ## 1. Every design of every channel
#
# `analyse` builds the designs per channel, closes each loop with the channel's plant, and reports poles, gain /
# phase / disk margins, the -3 dB bandwidth of Y/R and the step response; then the describing-function sweep over
# error amplitudes, the finite-difference study of `control.linearize`, and the check against the core simulator.

# %%
loops, traces = {}, {}
result = analyse(settings, amplitudes=amplitudes, eps_values=eps_values, loops=loops, traces=traces)
rows = table_rows(result)
display(Markdown(markdown_table(rows, channels=("X",))))

# %% [markdown]
# The other channels (Y and Z have X's plant, phi has theta's):

# %%
display(Markdown(markdown_table(rows, channels=("Y", "Z", "theta", "phi", "psi"))))

# %% [markdown]
# ## 2. Closed forms the LADRC must meet
#
# For the plant `b0/s^2` (no drag) bandwidth parameterisation puts the observer poles at `-wo` (triple) and the
# controller poles at `-wc` (double), and `Y/R = wc^2/(s + wc)^2`. The baseline's equivalent bandwidths and the
# poles `analyse` finds with drag (a small shift):

# %%
baseline = result["channels"]["X"]["designs"]["ladrc_baseline"]
print("equivalent bandwidths:", baseline["equivalent_bandwidths"])
print("closed-loop poles (with drag):", sorted((round(re, 3), round(im, 3)) for re, im in baseline["poles"]))
drag_free = analyse_loop(channel_plant("X", with_drag=False), settings.baseline_design("X"), with_step=False)
print("closed-loop poles (no drag):  ", sorted((round(float(p.real), 3), round(float(p.imag), 3) + 0.0) for p in drag_free.poles))

# %% [markdown]
# ## 3. Plots: Bode and Nyquist of the loop gains, equivalent bandwidths and margins against the error amplitude

# %%
paths = write_plots(result, loops, out, traces)
for path in paths:
    display(Markdown(f"`{path.name}`"), Image(filename=str(path)))

# %% [markdown]
# ## 4. The rest of the report
#
# The finite-difference step of `control.linearize` (at `[[e]]^0.9` the derivative at zero error is infinite, so
# the result depends on eps there), and the linear predictions against the core simulator for small steps:

# %%
report = markdown_report(result)
display(Markdown(report[report.index("## Finite-difference step"):]))

# %% [markdown]
# ## 5. Reading the table
#
# - The linear limit (a) and the tangent (c) are two different linear models of one nonlinear controller; the
#   describing-function model (b) depends on the error amplitude, and so do its equivalent bandwidths
#   (`wo_eq`, `wc_eq`; the amplitude plot above): the exponents below 1 (A, eta) stiffen the gains at small
#   errors, those above 1 (B) at large ones.
# - `ladrc_matched` is the LADRC a fair comparison should fly against it at that amplitude.
# - Margins and poles differ per reading: how B0 enters (quav_ftc/core/presets.py) matters as much as the gains.
