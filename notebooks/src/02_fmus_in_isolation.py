# %% [markdown]
# # 02 - The three FMUs, each alone
#
# `QuadrotorPlant.fmu`, `FaultTolerantController.fmu` and `Scenario.fmu` are FMI 2.0 co-simulation FMUs:
# Python slaves (`fmu_src/`) behind the project's C wrapper (`pyfmu_build`), thin adapters over the core
# library (docs/fmus.md). This notebook opens each with FMPy, lists its variables, drives it alone on recorded
# inputs and compares its outputs with a reference trace computed by the core library - what
# `quav-ftc fmu-test` does, shown step by step - and shows what a failing comparison and a refused input
# look like.
#
# **Parameters**: `FMU_DIR` a folder with the three built FMUs (`None`: build them now, a few seconds),
# `TRACE_DIR` the reference traces (`None`: the committed ones, tests/fmus/data), `OUT` a scratch folder
# (`None`: a new temporary folder).

# %% tags=["parameters"]
FMU_DIR = None
TRACE_DIR = None
OUT = None

# %%
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from IPython.display import Markdown, display

from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.cosim.regression import (FmuRunError, FmuRunner, assert_fmu_matches_reference, check_fmu, read_trace,
                                      write_trace)
from quav_ftc.fmus.build import FMU_SLAVES, build_fmus
from quav_ftc.fmus.tables import interface_table

out = Path(OUT) if OUT is not None else Path(tempfile.mkdtemp(prefix="quav-notebook02-"))
out.mkdir(parents=True, exist_ok=True)
fmus = ({name: Path(FMU_DIR) / f"{name}.fmu" for name in FMU_SLAVES} if FMU_DIR is not None
        else build_fmus(out / "fmus"))
# the committed traces of the test suite (tools/reference_traces.py writes them; this notebook runs in notebooks/)
trace_dir = Path(TRACE_DIR) if TRACE_DIR is not None else Path("..", "tests", "fmus", "data").resolve()
for name, path in fmus.items():
    print(f"{name:>24}: {path} ({path.stat().st_size / 1e3:.0f} kB)")

# %% [markdown]
# ## 1. What FMPy sees
#
# `fmpy.read_model_description` reads the modelDescription.xml; `fmpy.validation.validate_fmu` is FMPy's
# static check of the archive (an empty list: no problems).

# %%
for name, path in fmus.items():
    description = read_model_description(str(path))
    counts = {}
    for variable in description.modelVariables:
        counts[variable.causality] = counts.get(variable.causality, 0) + 1
    print(f"{name}: FMI {description.fmiVersion}, GUID {description.guid}, {counts}, "
          f"default experiment {description.defaultExperiment.stopTime} s / {description.defaultExperiment.stepSize} s; "
          f"validate_fmu problems: {validate_fmu(str(path))}")

# %% [markdown]
# The interface of each FMU, generated from its model description (`quav_ftc.fmus.tables`, the same
# tables as in the README; `<ch>` stands for each of the six channels):

# %%
for path in fmus.values():
    display(Markdown(interface_table(path)))

# %% [markdown]
# ## 2. Raw FMI calls: the Scenario FMU against the core
#
# Any FMI host does the same: instantiate, set parameters, initialise, then `doStep` and read outputs.
# The Scenario FMU has no inputs, so a few calls show its semantics (outputs after `doStep(t, h)` are the
# values at `t + h`) and that it serves the core's very numbers.

# %%
description = read_model_description(str(fmus["Scenario"]))
vr = {v.name: v.valueReference for v in description.modelVariables}
unzipped = out / "Scenario_unzipped"
shutil.unpack_archive(str(fmus["Scenario"]), str(unzipped), format="zip")
slave = FMU2Slave(guid=description.guid, unzipDirectory=str(unzipped),
                  modelIdentifier=description.coSimulation.modelIdentifier, instanceName="scenario")
slave.instantiate()
# fault_case is an FMI Enumeration: a host sets its item's value with fmi2SetInteger
fault_case = next(v for v in description.modelVariables if v.name == "fault_case")
items = {item.name: int(item.value) for item in fault_case.declaredType.items}
print(fault_case.declaredType.name, items)
slave.setInteger([vr["fault_case"]], [items["time_varying"]])
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
core = paper_scenario("time_varying")
names = ["X_ref", "rho_X", "rho_phi", "F_Z"]
t, h = 0.0, 0.5
for k in range(60):
    if k in (0, 21, 51, 59):
        fmu_values = slave.getReal([vr[n] for n in names])
        core_values = [core.reference(t)[0, 0], core.effectiveness(t)[0], core.effectiveness(t)[4], core.disturbance(t)[2]]
        print(f"t = {t:5.1f} s  FMU {np.round(fmu_values, 6)}  core {np.round(core_values, 6)}  "
              f"equal: {fmu_values == core_values}")
    slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    t = (k + 1) * h
slave.terminate()
slave.freeInstance()

# %% [markdown]
# ## 3. The committed reference traces
#
# `python3 tools/reference_traces.py` writes, per trace, the inputs an FMU is given and the outputs it must
# report, both computed by the core library (never by an FMU), and a manifest with the FMU's parameters and
# the tolerances.

# %%
manifest = json.loads((trace_dir / "traces.json").read_text())
display(Markdown("| trace | FMU | parameters | rtol | atol | what |\n|---|---|---|---|---|---|\n" + "\n".join(
    f"| `{m['name']}` | {m['fmu']} | `{m['parameters']}` | {m['rtol']:g} | {m['atol']:g} | {m['description']} |"
    for m in manifest)))

# %% [markdown]
# ## 4. Driving an FMU alone on recorded inputs
#
# `FmuRunner` opens the FMU with FMPy and, for every row k of the inputs, sets them and calls
# `doStep(t[k], h)`; the outputs read after initialisation and after each step line up with the reference rows.
# The plant of the first trace, against the core's trajectory:

# %%
entry = manifest[0]
inputs, reference = read_trace(trace_dir / entry["inputs"]), read_trace(trace_dir / entry["reference"])
with FmuRunner(fmus[entry["fmu"]]) as runner:
    outputs = runner.run(inputs, reference.names, entry["parameters"])
figure, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
for channel in ("X", "Z", "psi"):
    j = reference.names.index(channel)
    axes[0].plot(reference.time, reference.columns[channel], "k--", linewidth=1)
    axes[0].plot(reference.time, outputs[:, j], linewidth=0.8, label=f"{channel} (FMU)")
    axes[1].semilogy(reference.time, np.abs(outputs[:, j] - reference.columns[channel]) + 1e-300, label=channel)
axes[0].set_ylabel("FMU output, core dashed")
axes[0].legend(fontsize=8)
axes[1].set_ylabel("|FMU - core|")
axes[1].set_xlabel("t [s]")
axes[1].legend(fontsize=8)
figure.suptitle(f"{entry['fmu']} alone on the trace {entry['name']}")
plt.show()
print("largest difference over every output:", float(np.max(np.abs(outputs - np.column_stack(list(reference.columns.values()))))))

# %% [markdown]
# ## 5. Every trace, compared (what `quav-ftc fmu-test` does)
#
# `check_fmu` runs the FMU and compares each sample: it passes when
# `|value - reference| <= atol + rtol |reference|`; the summary names the worst channel.

# %%
for m in manifest:
    comparison = check_fmu(fmus[m["fmu"]], trace_dir / m["inputs"], trace_dir / m["reference"],
                           rtol=m["rtol"], atol=m["atol"], parameters=m["parameters"])
    print(f"{m['name']:>27}: {'PASS' if comparison.passed else 'FAIL'}  {comparison.summary()}")

# %% [markdown]
# The command line does the same (exit status 0 on a match, 1 on a mismatch, 2 on a bad file or an FMU error):

# %%
def fmu_test(fmu, inputs_csv, reference_csv, *options):
    command = [sys.executable, "-m", "quav_ftc.cli", "fmu-test", str(fmu), "--inputs", str(inputs_csv),
               "--reference", str(reference_csv), *options]
    done = subprocess.run(command, capture_output=True, text=True)
    print(f"$ quav-ftc fmu-test {Path(fmu).name} --inputs {Path(inputs_csv).name} --reference "
          f"{Path(reference_csv).name} {' '.join(options)}\nexit {done.returncode}: {(done.stdout + done.stderr).strip()}")
    return done.returncode


m = next(m for m in manifest if m["fmu"] == "FaultTolerantController")
options = [f"--rtol={m['rtol']!r}", f"--atol={m['atol']!r}", *(f"--parameter={k}={v}" for k, v in m["parameters"].items())]
assert fmu_test(fmus[m["fmu"]], trace_dir / m["inputs"], trace_dir / m["reference"], *options) == 0

# %% [markdown]
# A regression shows as exit status 1 with the worst channel. Here the reference of one output is moved by a
# relative 1e-6 from t = 0.25 s on, far above the trace's tolerance:

# %%
tampered = read_trace(trace_dir / m["reference"])
moved = tampered.names[0]
tampered.columns[moved] = np.where(tampered.time >= 0.25, tampered.columns[moved] * (1 + 1e-6), tampered.columns[moved])
tampered_csv = write_trace(out / "tampered_reference.csv", tampered.time, tampered.columns)
assert fmu_test(fmus[m["fmu"]], trace_dir / m["inputs"], tampered_csv, *options) == 1

# %% [markdown]
# ## 6. A refused input
#
# An effectiveness outside [0, 1] (or a non-finite input) makes `fmi2DoStep` return `fmi2Error` before anything
# changes; the FMU logs the reason, which reaches the host's logger, and `fmu-test` quotes it:

# %%
plant = next(m for m in manifest if m["fmu"] == "QuadrotorPlant")
bad = read_trace(trace_dir / plant["inputs"])
bad.columns["rho_X"] = np.where(bad.time >= 0.1, 1.5, bad.columns["rho_X"])
bad_csv = write_trace(out / "bad_inputs.csv", bad.time, bad.columns)
try:
    check_fmu(fmus["QuadrotorPlant"], bad_csv, trace_dir / plant["reference"])
except FmuRunError as error:
    print(error)

# %% [markdown]
# ## 7. The same check inside a user's own test suite
#
# `assert_fmu_matches_reference` is `check_fmu` raising `AssertionError` with the worst channel on a mismatch;
# a pytest test in a user's CI is then one call per trace:
#
# ```python
# from quav_ftc.cosim.regression import assert_fmu_matches_reference
#
# def test_plant_matches_its_reference():
#     assert_fmu_matches_reference("build/fmus/QuadrotorPlant.fmu", "traces/plant_inputs.csv",
#                                  "traces/plant_reference.csv", rtol=1e-9, atol=1e-12)
# ```

# %%
comparison = assert_fmu_matches_reference(fmus[plant["fmu"]], trace_dir / plant["inputs"], trace_dir / plant["reference"],
                                          rtol=plant["rtol"], atol=plant["atol"], parameters=plant["parameters"])
print(comparison.summary())
try:
    assert_fmu_matches_reference(fmus[m["fmu"]], trace_dir / m["inputs"], tampered_csv, rtol=m["rtol"], atol=m["atol"],
                                 parameters=m["parameters"])
except AssertionError as failure:
    print("AssertionError:", failure)
