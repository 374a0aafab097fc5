"""The quadrotor FMUs in hosts other than ours: fmusim (Modelica Reference-FMUs), the FMU Compliance
Checker, FMPy's simulate_fmu and OMSimulator (through its Lua interface), each FMU alone and from the
recorded inputs of its reference traces, compared with the traces' tolerances; and the user guide's
own-CI recipe run with fmusim and the Checker.

Each host computes its own step sizes (quav_ftc.system.conformance.HOST_MODELS): the tolerances of
tests/fmus/data/traces.json were measured to cover them, and the host models the measurement runs in
FMPy are checked here to be what the hosts do, bit for bit.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmi_tools import run_tool, tool
from fmpy.util import read_csv
from reference_traces import DATA_DIR, MANIFEST

from quav_ftc.cosim.regression import Trace, aligned_outputs, compare, compare_result, read_trace
from quav_ftc.cosim.values import parse_value
from quav_ftc.system.conformance import host_runs, host_value_text, is_start_value, omsimulator_script

REPO = Path(__file__).resolve().parents[2]
TRACES = json.loads((DATA_DIR / MANIFEST).read_text())
IDS = [t["name"] for t in TRACES]
CLEAN = ("0 Warning(s)", "0 Error(s)")


def _variables(fmu) -> dict:
    return {v.name: v for v in fmpy.read_model_description(str(fmu)).modelVariables}


def _grid(trace) -> tuple[float, float, float]:
    """(start, stop, step) of a trace's uniform grid."""
    t = read_trace(DATA_DIR / trace["inputs"]).time
    return float(t[0]), float(t[-1]), float(t[1] - t[0])


def _has_inputs(trace) -> bool:
    return bool(read_trace(DATA_DIR / trace["inputs"]).names)


def _defaults_only(fmu, trace) -> bool:
    variables = _variables(fmu)
    return all(is_start_value(variables[name], value) for name, value in trace["parameters"].items())


def _fmusim(fmu, trace, out: Path):
    start, stop, step = _grid(trace)
    variables = _variables(fmu)
    # the start values as the modelDescription types them (an Enumeration by its item's value)
    starts = [arg for name, value in trace["parameters"].items()
              for arg in ("--start-value", name, host_value_text(variables[name], value))]
    inputs = ["--input-file", str(DATA_DIR / trace["inputs"])] if _has_inputs(trace) else []
    return run_tool("fmusim", "--interface-type", "cs", "--start-time", repr(start), "--stop-time", repr(stop),
                    "--output-interval", repr(step), *starts, *inputs, "--output-file", str(out), str(fmu))


def _checker(fmu, trace, out: Path):
    _, stop, step = _grid(trace)
    inputs = ["-i", str(DATA_DIR / trace["inputs"])] if _has_inputs(trace) else []
    # -n 0: a row at every step (by default the Checker keeps 500 rows)
    return run_tool("fmuCheck.linux64", "-k", "cs", "-s", repr(stop), "-h", repr(step), "-n", "0", *inputs,
                    "-o", str(out), str(fmu))


def _host_model(fmu, trace, name) -> np.ndarray:
    inputs, reference = read_trace(DATA_DIR / trace["inputs"]), read_trace(DATA_DIR / trace["reference"])
    return host_runs(fmu, inputs, reference.names, trace["parameters"])[name]


def _outputs(result_csv, trace) -> np.ndarray:
    return aligned_outputs(read_trace(result_csv), read_trace(DATA_DIR / trace["reference"]))


def _assert_matches(result_csv, trace):
    comparison = compare_result(result_csv, DATA_DIR / trace["reference"], rtol=trace["rtol"], atol=trace["atol"])
    assert comparison.passed, f"{trace['name']}: {comparison.summary()}"
    return comparison


# ---------------------------------------------------------------------------- each FMU alone
@pytest.mark.parametrize("name", ["QuadrotorPlant", "FaultTolerantController", "Scenario"])
def test_fmusim_and_the_checker_run_each_fmu_alone_cleanly(name, quadrotor_fmus, tmp_path):
    fmu = quadrotor_fmus[name]
    checked = run_tool("fmuCheck.linux64", "-k", "cs", "-s", "1", "-h", "0.001", "-n", "0",
                       "-o", str(tmp_path / "check.csv"), str(fmu))
    report = checked.stdout + checked.stderr
    assert checked.returncode == 0 and all(text in report for text in CLEAN), report[-3000:]
    simulated = run_tool("fmusim", "--interface-type", "cs", "--stop-time", "1", "--output-interval", "0.001",
                         "--output-file", str(tmp_path / "fmusim.csv"), str(fmu))
    assert simulated.returncode == 0, simulated.stderr[-2000:]
    for result in (tmp_path / "check.csv", tmp_path / "fmusim.csv"):
        trace = read_trace(result)  # every value a finite number, time increasing
        assert trace.time.size == 1001 and abs(trace.time[-1] - 1.0) < 1e-12, result.name
        assert set(trace.names) == {v.name for v in _variables(fmu).values() if v.causality == "output"}


# ---------------------------------------------------------------------------- from recorded inputs
@pytest.mark.parametrize("trace", TRACES, ids=IDS)
def test_fmusim_replays_each_trace_within_its_tolerances(trace, quadrotor_fmus, tmp_path):
    fmu = quadrotor_fmus[trace["fmu"]]
    done = _fmusim(fmu, trace, tmp_path / "fmusim.csv")
    assert done.returncode == 0, done.stderr[-2000:]
    _assert_matches(tmp_path / "fmusim.csv", trace)
    # fmusim is the host model "differences_16_digits" exactly: steps t[k+1] - t[k], 16 digits printed
    np.testing.assert_array_equal(_outputs(tmp_path / "fmusim.csv", trace),
                                  _host_model(fmu, trace, "differences_16_digits"))


def test_the_compliance_checker_replays_every_trace_of_default_parameters_within_its_tolerances(quadrotor_fmus,
                                                                                              tmp_path):
    # The Checker has no start-value option, and its input file, set again before every step, cannot
    # carry a fixed parameter (FMI 2.0 forbids setting one after initialisation): it replays the
    # traces whose parameters are the FMU's start values, one per FMU (docs/fmus.md says so).
    replayed = []
    for trace in TRACES:
        fmu = quadrotor_fmus[trace["fmu"]]
        if not _defaults_only(fmu, trace):
            continue
        done = _checker(fmu, trace, tmp_path / f"{trace['name']}.csv")
        report = done.stdout + done.stderr
        assert done.returncode == 0 and all(text in report for text in CLEAN), report[-3000:]
        _assert_matches(tmp_path / f"{trace['name']}.csv", trace)
        # the Checker is the host model "accumulated_time" exactly: h added to its time, inputs interpolated there
        np.testing.assert_array_equal(_outputs(tmp_path / f"{trace['name']}.csv", trace),
                                      _host_model(fmu, trace, "accumulated_time"))
        replayed.append(trace["fmu"])
    assert sorted(set(replayed)) == sorted(quadrotor_fmus), replayed


def _typed(variables, parameters) -> dict:
    values = {}
    for name, value in parameters.items():
        variable = variables[name]
        kind = "Integer" if variable.type == "Enumeration" else variable.type
        values[name] = parse_value(kind, host_value_text(variable, value))
    return values


@pytest.mark.parametrize("trace", TRACES, ids=IDS)
def test_fmpy_simulate_fmu_replays_each_trace_within_its_tolerances(trace, quadrotor_fmus):
    fmu = quadrotor_fmus[trace["fmu"]]
    start, stop, step = _grid(trace)
    reference = read_trace(DATA_DIR / trace["reference"])
    result = fmpy.simulate_fmu(str(fmu), start_time=start, stop_time=stop, output_interval=step,
                               input=read_csv(DATA_DIR / trace["inputs"]) if _has_inputs(trace) else None,
                               start_values=_typed(_variables(fmu), trace["parameters"]), output=reference.names)
    outputs = aligned_outputs(Trace(Path("simulate_fmu"), result["time"], {n: result[n] for n in reference.names}),
                              reference)
    comparison = compare(outputs, reference, trace["rtol"], trace["atol"])
    assert comparison.passed, f"{trace['name']}: {comparison.summary()}"
    # simulate_fmu is the host model "differences" exactly
    np.testing.assert_array_equal(outputs, _host_model(fmu, trace, "differences"))


@pytest.mark.parametrize("trace", TRACES, ids=IDS)
def test_omsimulator_replays_each_trace_within_its_tolerances(trace, quadrotor_fmus, tmp_path):
    # its command line reads no input file: the Lua script of quav-ftc conformance, with the
    # parameters set by their modelDescription type (an Enumeration through oms_setInteger)
    fmu = quadrotor_fmus[trace["fmu"]]
    start, stop, step = _grid(trace)
    variables = _variables(fmu)
    reference = read_trace(DATA_DIR / trace["reference"])
    script = omsimulator_script(
        fmu, reference.names, tmp_path / "oms.csv",
        inputs_csv=DATA_DIR / trace["inputs"] if _has_inputs(trace) else None, start=start, stop=stop, step=step,
        parameters=[(variables[n].type, n, host_value_text(variables[n], v)) for n, v in trace["parameters"].items()])
    (tmp_path / "replay.lua").write_text(script)
    done = run_tool("OMSimulator", str(tmp_path / "replay.lua"), cwd=tmp_path)
    complaints = re.findall(r"^(?:warning|error):.*$", done.stdout + done.stderr, re.MULTILINE)
    assert done.returncode == 0 and not complaints, (done.stdout + done.stderr)[-3000:]
    _assert_matches(tmp_path / "oms.csv", trace)


def test_a_standalone_fmu_replays_its_trace_in_fmusim_and_the_checker(standalone_fmus, tmp_path):
    # the trace most sensitive to the hosts' steps, in the FMU as users get it
    trace = next(t for t in TRACES if t["name"] == "controller_cc2_paper")
    fmu = standalone_fmus[trace["fmu"]]
    assert _fmusim(fmu, trace, tmp_path / "fmusim.csv").returncode == 0
    done = _checker(fmu, trace, tmp_path / "check.csv")
    assert done.returncode == 0 and all(text in done.stdout + done.stderr for text in CLEAN)
    for result in ("fmusim.csv", "check.csv"):
        comparison = _assert_matches(tmp_path / result, trace)
        assert comparison.error > 0.0  # the hosts' steps do move the outputs: the tolerance is what lets them pass


# ---------------------------------------------------------------------------- the user guide's recipe
def _recipe() -> str:
    text = (REPO / "docs" / "user_guide.md").read_text()
    found = re.search(r"<!-- own-ci-recipe:begin -->\s*```bash\n(.*?)```\s*<!-- own-ci-recipe:end -->", text, re.DOTALL)
    assert found, "docs/user_guide.md: the own-CI recipe between <!-- own-ci-recipe:begin/end --> markers is missing"
    return found.group(1)


def test_the_user_guide_ci_recipe_runs_with_fmusim_and_the_checker(tmp_path):
    tools = {tool(name).parent for name in ("fmusim", "fmuCheck.linux64")}
    path = os.pathsep.join([*map(str, tools), str(Path(sys.executable).parent), "/usr/bin", "/bin"])
    done = subprocess.run(["bash", "-euo", "pipefail", "-c", _recipe()], check=False, cwd=tmp_path,
                          capture_output=True, text=True, timeout=900,
                          env={"PATH": path, "HOME": str(tmp_path), "TRACES": str(DATA_DIR)})
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    lines = done.stdout.splitlines()
    assert any("fmu-test" in line and "match" in line for line in lines), done.stdout
    assert sum("fmusim.csv" in line and " match " in line for line in lines) == 1, done.stdout
    assert sum("checker.csv" in line and " match " in line for line in lines) == 1, done.stdout


def test_the_compliance_checker_cannot_set_a_parameter(quadrotor_fmus, tmp_path):
    # why the Checker replays only the traces of default parameters (the skips above): a parameter in
    # its input file is set again before every step, which the FMU refuses as FMI 2.0 requires ...
    plant = quadrotor_fmus["QuadrotorPlant"]
    (tmp_path / "substeps.csv").write_text("time,substeps\n0,1\n1,1\n")
    done = run_tool("fmuCheck.linux64", "-k", "cs", "-s", "0.01", "-h", "0.001", "-i", str(tmp_path / "substeps.csv"),
                    "-o", str(tmp_path / "out.csv"), str(plant))
    report = done.stdout + done.stderr
    assert "'substeps'" in report and "cannot be set in state StepComplete" in report
    assert "1 Error(s)" in report
    # ... and a String parameter (if an FMU has one) it does not read at all
    strings = [(fmu, v.name) for fmu in quadrotor_fmus.values() for v in _variables(fmu).values()
               if v.causality == "parameter" and v.type == "String"]
    if strings:  # the Scenario's scenario_json
        fmu, name = strings[0]
        (tmp_path / "string.csv").write_text(f"time,{name}\n0,1\n")
        done = run_tool("fmuCheck.linux64", "-k", "cs", "-s", "0.01", "-h", "0.001", "-i", str(tmp_path / "string.csv"),
                        str(fmu))
        assert f"Cannot process variable '{name}'" in done.stdout + done.stderr
