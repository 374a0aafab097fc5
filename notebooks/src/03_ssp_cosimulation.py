# %% [markdown]
# # 03 - The SSP system, co-simulated from FMPy
#
# `quav-ftc build` packs the three FMUs, the wiring (`SystemStructure.ssd`) and the parameter sets (`.ssv`) into
# one `.ssp` archive; `quav-ftc simulate` runs it with the project's fixed-step master on FMPy (Gauss-Seidel by
# default, Jacobi as an option; `quav_ftc.cosim.master`). This notebook reads the archive, runs it, checks it
# against the core reference simulator, swaps parameter sets, compares Gauss-Seidel with Jacobi, and flies a
# custom fault written as a data file: a core scenario file, handed whole to the Scenario FMU through an `.ssv`
# parameter set, and a step fault as plain Scenario parameters.
#
# **Parameters**: `SSP` an archive from `quav-ftc build` (`None`: build one now), `STOP_TIME` [s] of the paper
# runs, `CUSTOM_FAULT_ONSET` and `CUSTOM_STOP_TIME` [s] of the custom fault, `OUT` a scratch folder (`None`: a new
# temporary folder). The test suite runs 2 s versions.

# %% tags=["parameters"]
SSP = None
STOP_TIME = 50.0
CUSTOM_FAULT_ONSET = 5.0
CUSTOM_STOP_TIME = 15.0
OUT = None

# %%
import dataclasses
import json
import shutil
import tempfile
import zipfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

from quav_ftc.core.metrics import MetricSettings, format_metric, run_metrics
from quav_ftc.core.scenario_file import load_scenario, paper_scenario
from quav_ftc.core.simulator import simulate
from quav_ftc.core.vocabulary import CHANNELS
from quav_ftc.cosim.ssp_files import ssv_text
from quav_ftc.cosim.system import read_system
from quav_ftc.fmus.parameters import scenario_json_parameters
from quav_ftc.paper.simulate import simulate_ssp_file
from quav_ftc.system.archive import build_ssp

out = Path(OUT) if OUT is not None else Path(tempfile.mkdtemp(prefix="quav-notebook03-"))
out.mkdir(parents=True, exist_ok=True)
ssp = Path(SSP) if SSP is not None else build_ssp(out / "build")
settings = MetricSettings(transient_end=min(5.0, STOP_TIME / 4))
print(ssp)

# %% [markdown]
# ## 1. What the archive holds

# %%
with zipfile.ZipFile(ssp) as archive:
    for info in archive.infolist():
        print(f"{info.file_size / 1e3:9.1f} kB  {info.filename}")

# %% [markdown]
# `read_system` parses and schema-checks it (the SSP 1.0 XSDs FMPy ships): the components, which one is sampled
# (the controller: its outputs after `doStep(t, h)` hold over `[t, t + h)`), the connections, the default
# experiment and the parameter sets the archive offers. The SSD binds one set per component (the paper preset,
# `cc2`, the constant fault: what any SSP engine runs); any other set is applied on top by name.

# %%
system = read_system(ssp)
for component in system.components:
    print(f"{component.name:>10}: {component.source}, {len(component.inputs)} inputs, {len(component.outputs)} outputs, "
          f"sampled={component.sampled}, bindings {[b.source for b in component.bindings]}")
print(f"{len(system.connections)} connections, experiment {system.start_time:g}-{system.stop_time:g} s, step {system.step_size:g} s")
print("parameter sets:", {name: sorted(parts) for name, parts in system.parameter_sets.items()})

# %% [markdown]
# ## 2. One run, and the core reference simulator beside it
#
# `simulate_ssp_file` is the Python API of `quav-ftc simulate`: it returns the recorded outputs (`run`), the same
# as a core `SimulationResult` (`result`), and what the parameters amounted to. Gauss-Seidel in the order
# Scenario, Controller, Plant is the true sampled-data loop, so it must reproduce the reference simulator.

# %%
gauss_seidel = simulate_ssp_file(ssp, stop_time=STOP_TIME)
meta = gauss_seidel.run.meta
print(f"{gauss_seidel.run.status}: {meta['steps']} steps of {meta['step_size']:g} s, order {' -> '.join(meta['order'])}, "
      f"{meta['wall_time_s']:.2f} s wall; controller {gauss_seidel.controller}, preset {gauss_seidel.preset}, "
      f"fault case {gauss_seidel.fault_case}")
scenario = dataclasses.replace(paper_scenario("constant"), duration=STOP_TIME)
core = simulate(scenario, "paper", "cc2")
for name in ("state", "control", "eso"):
    gap = np.max(np.abs(getattr(gauss_seidel.result, name) - getattr(core, name)))
    print(f"max |co-simulation - core| of {name}: {gap:.3g}")

# %% [markdown]
# ## 3. Gauss-Seidel versus Jacobi
#
# Jacobi steps every component on the values of `t_k` and passes all outputs on at the end of the macro step:
# every link out of the controller gets one step (1 ms) of delay. The metrics show what that costs.

# %%
jacobi = simulate_ssp_file(ssp, stop_time=STOP_TIME, algorithm="jacobi")
windows = dataclasses.replace(scenario)
rows = []
for label, outcome in (("gauss-seidel", gauss_seidel), ("jacobi", jacobi)):
    metrics = run_metrics(outcome.result, windows, settings)
    rows.append(f"| {label} | {outcome.run.status} | " + " | ".join(
        format_metric(metrics[c]["rmse"] * (1e3 if c in ("X", "Y", "Z") else np.degrees(1.0)))
        if metrics[c]["rmse"] is not None else "-" for c in ("X", "Y", "Z", "psi"))
        + f" | {format_metric(metrics['Z']['chattering_index'])} |")
display(Markdown("| master | status | RMSE X [mm] | RMSE Y [mm] | RMSE Z [mm] | RMSE psi [deg] | chattering U_Z [1/s] |\n"
                 "|---|---|---|---|---|---|---|\n" + "\n".join(rows)))
figure, axes = plt.subplots(figsize=(8, 3))
for label, outcome in (("gauss-seidel", gauss_seidel), ("jacobi", jacobi)):
    axes.plot(outcome.result.t, outcome.result.channel_error("Z") * 1e3, linewidth=0.8, label=label)
axes.set_xlabel("t [s]")
axes.set_ylabel("e_Z [mm]")
axes.legend()
plt.show()

# %% [markdown]
# ## 4. Swapping parameter sets
#
# A controller set (`adrc`, `cc1`, `cc2`), a preset set (`table1`, `rigid_body`) and a fault-case set (`none`,
# `constant`, `time_varying`) are applied in the order given, on top of the SSD's bindings
# (`quav-ftc simulate build/quav_ftc.ssp --parameter-set rigid_body --parameter-set adrc`).

# %%
choices = [[], ["adrc"], ["cc1"], ["time_varying"], ["rigid_body"], ["rigid_body", "adrc"]]
rows = []
for sets in choices:
    outcome = simulate_ssp_file(ssp, sets, stop_time=STOP_TIME)
    metrics = run_metrics(outcome.result, outcome.scenario, settings)
    rmse = [metrics[c]["rmse"] for c in ("X", "Z")]
    rows.append(f"| {' + '.join(sets) or '(SSD defaults)'} | {outcome.controller} | {outcome.preset} | {outcome.fault_case} | "
                f"{outcome.run.status} | " + " | ".join("-" if v is None else format_metric(v * 1e3) for v in rmse)
                + f" | {outcome.run.meta['wall_time_s']:.2f} |")
display(Markdown("| parameter sets | controller | preset | fault case | status | RMSE X [mm] | RMSE Z [mm] | wall [s] |\n"
                 "|---|---|---|---|---|---|---|---|\n" + "\n".join(rows)))

# %% [markdown]
# ## 5. A custom fault, written as data
#
# The fault: channel X loses effectiveness from `CUSTOM_FAULT_ONSET` on, every other channel stays healthy;
# disturbances and reference as in the paper.
#
# **As a scenario file.** The scenario format of `quav_ftc.core.scenario` (JSON) says it directly: one profile,
# for X, a ramp from 1 to 0.3 over 1 s (a channel without a profile is healthy). The file is derived here from
# the shipped paper scenario; the reference simulator runs it.

# %%
document = paper_scenario("constant").to_dict()
document.update(name="x_ramp", description="rho_X ramps from 1 to 0.3 over 1 s from the onset, the other channels healthy",
                duration=CUSTOM_STOP_TIME)
document["faults"] = {"onset": CUSTOM_FAULT_ONSET, "profiles": {"X": {"type": "ramp", "value": 0.3, "duration": 1.0}}}
scenario_file = out / "x_ramp.json"
scenario_file.write_text(json.dumps(document, indent=1))
print(json.dumps(document["faults"]))
x_ramp = load_scenario(scenario_file)
core_ramp = simulate(x_ramp, "paper", "cc2")
print(core_ramp.status, f"{core_ramp.meta['wall_time_s']:.2f} s wall")

# %% [markdown]
# **The same file in the co-simulation.** The Scenario FMU's String parameter `scenario_json` takes a whole
# scenario document (docs/fmus.md). An `.ssv` file named `resources/<set>.Scenario.ssv` inside the archive makes
# it a parameter set `<set>`: `ssv_text` writes the XML, `scenario_json_parameters` the parameter, and any zip
# tool adds the file to (a copy of) the archive.

# %%
def with_parameter_set(archive, name, component, parameters, description=""):
    """A copy of ``archive`` with the parameter set ``name`` for ``component`` added."""
    copy = out / f"with_{name}.ssp"
    shutil.copyfile(archive, copy)
    with zipfile.ZipFile(copy, "a") as zipped:
        zipped.writestr(f"resources/{name}.{component}.ssv", ssv_text(f"{name}.{component}", parameters, description))
    return copy


ramp_ssp = with_parameter_set(ssp, "x_ramp", "Scenario", scenario_json_parameters(x_ramp))
cosim_ramp = simulate_ssp_file(ramp_ssp, ["x_ramp"], stop_time=CUSTOM_STOP_TIME)
print(cosim_ramp.run.status, f"{cosim_ramp.run.meta['wall_time_s']:.2f} s wall")
print("max |co-simulation - core| of the states:", f"{np.max(np.abs(cosim_ramp.result.state - core_ramp.state)):.3g}")

# %%
figure, axes = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True)
axes[0].plot(cosim_ramp.result.t, cosim_ramp.result.effectiveness[:, 0], label="rho_X (Scenario FMU)")
axes[0].plot(core_ramp.t, core_ramp.effectiveness[:, 0], "k--", linewidth=0.8, label="rho_X (core)")
axes[0].legend(fontsize=8)
axes[1].plot(cosim_ramp.result.t, cosim_ramp.result.channel_error("X") * 1e3, label="co-simulation")
axes[1].plot(core_ramp.t, core_ramp.channel_error("X") * 1e3, "k--", linewidth=0.8, label="core")
axes[1].set_ylabel("e_X [mm]")
axes[1].set_xlabel("t [s]")
axes[1].legend(fontsize=8)
plt.show()
metrics = run_metrics(cosim_ramp.result, x_ramp, settings)  # windows from the scenario file
print({k: metrics["X"][k] for k in ("rmse_post_fault", "max_abs_error_post_fault", "recovery_time_relative_s")})

# %% [markdown]
# **As plain Scenario parameters.** Faults of the paper's family (a step or a sine per channel, one onset) are
# also numeric Scenario parameters, which any SSP tool's parameter editor shows one by one: here a step of X to
# 0.3, checked against the same step written as a scenario file.

# %%
step = {"fault_case": "constant", "fault_onset": CUSTOM_FAULT_ONSET, "duration": CUSTOM_STOP_TIME,
        **{f"fault_value_{c}": (0.3 if c == "X" else 1.0) for c in CHANNELS}}
step_ssp = with_parameter_set(ssp, "x_step", "Scenario", step, "rho_X = 0.3 from the onset, the other channels healthy")
with zipfile.ZipFile(step_ssp) as zipped:
    print(zipped.read("resources/x_step.Scenario.ssv").decode())
cosim_step = simulate_ssp_file(step_ssp, ["x_step"], stop_time=CUSTOM_STOP_TIME)
document["faults"] = {"onset": CUSTOM_FAULT_ONSET, "profiles": {"X": {"type": "step", "value": 0.3}}}
step_file = out / "x_step.json"
step_file.write_text(json.dumps(document, indent=1))
x_step = load_scenario(step_file)
core_step = simulate(x_step, "paper", "cc2")
print(cosim_step.run.status, "max |co-simulation - core| of the states:",
      f"{np.max(np.abs(cosim_step.result.state - core_step.state)):.3g}")
