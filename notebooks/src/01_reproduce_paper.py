# %% [markdown]
# # 01 - The paper's simulations, step by step with the core library
#
# Liu et al., *Fault-Tolerant Control for Quadrotor Based on Fixed-Time ESO*, Mathematics 2022, 10, 4386,
# section 4: a helical reference (eq. 38), disturbances for 10-20 s (eq. 37) and an actuator-effectiveness
# fault from 25 s, either constant (eq. 39-40) or time-varying (eq. 41-42), flown by three controllers:
#
# | name | what it is |
# |---|---|
# | `adrc` | classic ADRC (eq. 10): tracking differentiator, linear ESO, ADRC law |
# | `cc1` | "Composite Controller 1": ADRC law + fixed-time ESO (eq. 11) |
# | `cc2` | "Composite Controller 2" (the paper's proposal): fixed-time ESO + fixed-time feedback (eq. 15) |
#
# This notebook does by hand what `quav-ftc reproduce` does in one command (docs/reproduce.md): load the
# scenario files, run the reference simulator, draw the figures, compute the metrics and check the paper's
# claims. Every function called here is the library's; nothing is re-implemented.
#
# **Parameters** (the next cell; the test suite overrides it with a 6 s version of the scenario):
#
# - `DURATION` [s]: length of every run (the paper does not state it; 50 s here);
# - `DISTURBANCE_WINDOW` [s] and `FAULT_ONSET` [s]: when eq. (37) acts and when the fault starts (paper: 10-20 s, 25 s);
# - `TRANSIENT_END` [s]: the metrics' evaluation window starts here (after the initial transient);
# - `PRESET`: a core preset (`quav_ftc.core.presets.PRESET_NAMES`), `JOBS`: worker processes,
#   `OUT`: folder for the figures (`None`: a new temporary folder).

# %% tags=["parameters"]
DURATION = 50.0
DISTURBANCE_WINDOW = (10.0, 20.0)
FAULT_ONSET = 25.0
TRANSIENT_END = 5.0
PRESET = "paper"
JOBS = 2
OUT = None

# %%
import dataclasses
import json
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from IPython.display import Image, Markdown, display

from quav_ftc.core.metrics import MetricSettings, run_metrics
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import simulate
from quav_ftc.core.vocabulary import CONTROLLERS, FAULT_CASES, REFERENCE_CHANNELS
from quav_ftc.paper import plots
from quav_ftc.paper.claims import claims_markdown, evaluate_claims
from quav_ftc.paper.reproduce import initial_tracking_errors, run_simulations, summary_markdown

out = Path(OUT) if OUT is not None else Path(tempfile.mkdtemp(prefix="quav-notebook01-"))
figures = out / "figures"
figures.mkdir(parents=True, exist_ok=True)
preset = get_preset(PRESET)
print(f"preset {preset.name}: {preset.description}")
print(f"figures go to {figures}")

# %% [markdown]
# ## 1. The scenarios are data files
#
# The three scenarios ship as JSON files (`quav_ftc/data/scenarios/paper_*.json`, format in the docstring of
# `quav_ftc.core.scenario`). `paper_scenario(case)` loads one; `dataclasses.replace` derives variants (here:
# the duration, the disturbance window and the fault onset of the parameters cell). The fault part of each:

# %%
def timed(case):
    base = paper_scenario(case)
    start, end = DISTURBANCE_WINDOW
    return dataclasses.replace(base, duration=DURATION,
                               disturbances=dataclasses.replace(base.disturbances, start=start, end=end),
                               faults=dataclasses.replace(base.faults, onset=FAULT_ONSET))


scenarios = {case: timed(case) for case in FAULT_CASES}
settings = MetricSettings(transient_end=TRANSIENT_END)
for case, scenario in scenarios.items():
    print(f"{case}: {scenario.duration:g} s at {scenario.sample_time:g} s, fault onset {scenario.fault_onset:g} s")
    print("  faults:", json.dumps(scenario.to_dict()["faults"]["profiles"]))

# %% [markdown]
# ## 2. Disturbance curves (paper Figures 3-6)
#
# eq. (37), active inside `DISTURBANCE_WINDOW` (paper: 10 <= t <= 20 s). `quav_ftc.paper.plots` writes each figure as a PNG; the notebook shows the file.

# %%
for channel in REFERENCE_CHANNELS:
    display(Image(filename=str(plots.plot_disturbance(scenarios["constant"], channel,
                                                      figures / f"disturbance_{channel}.png"))))

# %% [markdown]
# ## 3. One run, looked at closely
#
# `simulate(scenario, preset, controller)` runs the sampled-data loop (controller at the sample time with a
# zero-order hold, plant by RK4) and returns a `SimulationResult`: time, the 12 states, the references
# (theta_d, phi_d are the controller's attitude inverse solution), the 7 applied controls, rho, F, the ESO
# estimates and the true total disturbance. A diverging run is not an exception: `status` says `diverged`
# and `message` says why.

# %%
one = simulate(scenarios["constant"], preset, "cc2")
print(one.status, one.message or "", {k: one.meta[k] for k in ("controller", "sample_time", "wall_time_s") if k in one.meta})
print("arrays:", {name: getattr(one, name).shape for name in ("t", "state", "reference", "control", "eso")})
k = int(np.searchsorted(one.t, min(FAULT_ONSET + 0.5, one.t[-1])))
print(f"at t = {one.t[k]:g} s: rho = {one.effectiveness[k].round(3)}, "
      f"e_X = {one.channel_error('X')[k]:.2e} m, e_Z = {one.channel_error('Z')[k]:.2e} m")

# %% [markdown]
# ## 4. All nine runs
#
# Three controllers x three fault cases, in `JOBS` processes (`quav_ftc.paper.reproduce.run_simulations`, what the
# command uses).

# %%
tasks = {f"{case}/{controller}": (preset, controller, scenarios[case])
         for case in FAULT_CASES for controller in CONTROLLERS}
results = run_simulations(tasks, JOBS, progress=False)
runs = {key: {"status": r.status, "message": r.message} for key, r in results.items()}
for key, record in runs.items():
    print(f"{key:>22}: {record['status']} {record['message']}")
by_case = {case: {c: results[f"{case}/{c}"] for c in CONTROLLERS} for case in FAULT_CASES}

# %% [markdown]
# ## 5. Trajectories, responses and tracking errors (paper Figures 7-24)
#
# `plots.figure_batches` lists every figure of the reproduction, one batch per fault case; `plots.draw` draws a
# batch (here in `JOBS` processes). The notebook shows the 3-D trajectories, then per fault case the responses
# and the tracking errors of X, Y, Z and psi (three controllers overlaid, reference dashed).

# %%
batches = plots.figure_batches(scenarios, by_case, figures)
with ProcessPoolExecutor(max_workers=JOBS) as pool:
    written = [path for paths in pool.map(plots.draw, batches) for path in paths]
print(f"{len(written)} figures in {figures}")


def show(pattern):
    for path in sorted(figures.glob(pattern)):
        display(Markdown(f"`{path.name}`"), Image(filename=str(path)))


show("*_trajectory.png")

# %% [markdown]
# ### Constant fault (eq. 39-40): responses (Figures 8-11) and errors (Figures 12-15)

# %%
show("*constant_response_*.png")
show("*constant_error_*.png")

# %% [markdown]
# ### Time-varying fault (eq. 41-42): responses (Figures 17-20) and errors (Figures 21-24)

# %%
show("*time_varying_response_*.png")
show("*time_varying_error_*.png")

# %% [markdown]
# What the figures do not show well, the applied controls (chattering) and the ESO's estimation error:

# %%
show("time_varying_control.png")
show("time_varying_eso_error.png")

# %% [markdown]
# ## 6. Metrics
#
# `run_metrics(result, scenario)` gives every metric per channel (definitions and windows: docs/reproduce.md),
# assembled into the `metrics.json` shape `{fault_case: {controller: {channel: {metric: value}}}}`.
# The summary table (positions in mm, yaw in deg; its column headers name the windows in use, those of the
# parameters cell):

# %%
metrics = {case: {c: run_metrics(results[f"{case}/{c}"], scenarios[case], settings) for c in CONTROLLERS}
           for case in FAULT_CASES}
display(Markdown(summary_markdown(metrics, settings, DISTURBANCE_WINDOW)))

# %% [markdown]
# ## 7. The paper's claims, measured
#
# `evaluate_claims` turns each claim of section 4 into a numeric criterion and gives a verdict with the numbers
# behind it (thresholds are ours: the paper gives none; see docs/reproduce.md). With shortened parameters the
# verdicts rest on less data than the full run's: only the default settings give the documented verdicts.

# %%
claims = evaluate_claims(metrics, runs, initial_tracking_errors(scenarios["constant"]), settings)
display(Markdown("| # | claim | verdict |\n|---|---|---|\n" + "\n".join(
    f"| {i} | {c['claim']} | **{c['verdict']}** |" for i, c in enumerate(claims, 1))))

# %%
display(Markdown(claims_markdown(claims, PRESET, quick=DURATION < paper_scenario("constant").duration)))

# %% [markdown]
# The same numbers, files and figures in one command: `quav-ftc reproduce --out results` (`--preset rigid_body`
# for the thrust-vector coupling; `--quick` for 30 s runs).
