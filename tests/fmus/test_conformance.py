"""``quav-ftc conformance``: the FMUs' evidence in the FMI cross-check layout, replayed as its ReadMe
says in FMPy (simulate_fmu and FMPy's cross-check), fmusim, the FMU Compliance Checker and
OMSimulator, each compared with the evidence's own tolerances."""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path
from types import SimpleNamespace

import fmpy
import fmpy.cross_check.cross_check as fmpy_cross_check
import numpy as np
import pytest
import scipy.io
from fmi_tools import run_tool, tool
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
from fmpy.util import read_csv, read_ref_opt_file, validate_result
from reference_traces import DATA_DIR, MANIFEST

from quav_ftc.cosim.regression import Trace, aligned_outputs, compare, compare_result, read_trace, write_trace
from quav_ftc.system.conformance import EVIDENCE, host_value_text, is_start_value

#: The cross-check repository's path of an exporting tool's FMUs: fmus/<FMI version>/<type>/<platform>/<tool>/<version>.
LAYOUT = ("fmus", "2.0", "cs", "linux64", "quav-ftc", version("quav-ftc"))
MODELS = tuple(EVIDENCE)
MANIFEST_ENTRIES = {t["name"]: t for t in json.loads((DATA_DIR / MANIFEST).read_text())}


def _write(root: Path, extra=()) -> tuple[Path, int, str, str]:
    out = root.joinpath(*LAYOUT)
    return out, *_cli(["conformance", "--out", str(out), *extra])


def _cli(argv) -> tuple[int, str, str]:
    done = subprocess.run([sys.executable, "-m", "quav_ftc.cli", *argv], check=False, capture_output=True, text=True,
                          timeout=900)
    return done.returncode, done.stdout, done.stderr


@pytest.fixture(scope="module")
def evidence(tmp_path_factory) -> Path:
    """The command as a user runs it: the FMUs built standalone into the model folders."""
    out, status, stdout, stderr = _write(tmp_path_factory.mktemp("cross_check"))
    assert status == 0, stderr[-3000:]
    assert stdout.count("\n") == len(MODELS) and all(f"{m}.fmu" in stdout for m in MODELS)
    return out


@pytest.fixture(scope="module")
def linked_evidence(quadrotor_fmus, tmp_path_factory) -> Path:
    """The same from the linked FMUs of the test session (--fmus)."""
    out, status, _, stderr = _write(tmp_path_factory.mktemp("cross_check_linked"),
                                    ["--fmus", str(quadrotor_fmus["Scenario"].parent)])
    assert status == 0, stderr[-3000:]
    return out


def _options(folder: Path) -> dict:
    return read_ref_opt_file(str(folder / f"{folder.name}_ref.opt"))


def _check(result_csv: Path, folder: Path):
    options = _options(folder)
    return compare_result(result_csv, folder / f"{folder.name}_ref.csv", rtol=options["RelTol"],
                          atol=options["AbsTol"])


def _readme_commands(folder: Path, language: str) -> list[str]:
    text = (folder / "ReadMe.md").read_text()
    return [block for block in re.findall(rf"```{language}\n(.*?)```", text, re.DOTALL)]


def _run_readme_line(line: str, folder: Path) -> subprocess.CompletedProcess:
    """One command of the ReadMe, run in the model folder: a tool by its name, or python3."""
    argv = shlex.split(line, comments=True)
    if argv[0] == "python3":
        return subprocess.run([sys.executable, *argv[1:]], check=False, cwd=folder, capture_output=True, text=True,
                              timeout=600)
    return run_tool(argv[0], *argv[1:], cwd=folder)


def _compare_as_readme_says(folder: Path) -> str:
    (compare_block,) = [b for b in _readme_commands(folder, "bash") if "compare_result" in b]
    done = _run_readme_line(compare_block.strip(), folder)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


# ---------------------------------------------------------------------------- the files
@pytest.mark.parametrize("model", MODELS)
def test_each_model_folder_holds_the_cross_check_files(evidence, model):
    folder = evidence / model
    trace = MANIFEST_ENTRIES[EVIDENCE[model][0]]
    description = fmpy.read_model_description(str(folder / f"{model}.fmu"))
    inputs = [v.name for v in description.modelVariables if v.causality == "input"]
    expected = {f"{model}.fmu", f"{model}_ref.csv", f"{model}_ref.opt", f"{model}_replay.lua", "ReadMe.md"}
    assert {p.name for p in folder.iterdir()} == expected | ({f"{model}_in.csv"} if inputs else set())
    assert description.coSimulation.needsExecutionTool is False  # standalone: built as quav-ftc build does
    # CSVs by the cross-check rules: quoted names on line 1, time first, at most 10 variables, at most 1 MB
    reference = read_trace(folder / f"{model}_ref.csv")
    assert (folder / f"{model}_ref.csv").read_text().splitlines()[0].startswith('"time","')
    assert 1 <= len(reference.names) <= 10 and (folder / f"{model}_ref.csv").stat().st_size <= 1_000_000
    committed = read_trace(DATA_DIR / trace["reference"])
    for name in reference.names:  # the same core computation as the committed trace
        np.testing.assert_array_equal(reference.columns[name], committed.columns[name])
    if inputs:
        recorded = read_trace(folder / f"{model}_in.csv")
        assert recorded.names == inputs and (folder / f"{model}_in.csv").stat().st_size <= 1_000_000
        np.testing.assert_array_equal(recorded.time, reference.time)
    # the options: the rules' four elements, the trace's grid, and the manifest's measured tolerances
    options = _options(folder)
    assert (options["StartTime"], options["StopTime"], options["StepSize"]) == (
        reference.time[0], reference.time[-1], reference.time[1] - reference.time[0])
    assert (options["RelTol"], options["AbsTol"]) == (trace["rtol"], trace["atol"])
    # start values only: the cross-check has no place for parameters
    variables = {v.name: v for v in description.modelVariables}
    assert all(is_start_value(variables[n], v) for n, v in trace["parameters"].items())
    readme = (folder / "ReadMe.md").read_text()
    for text in ("## What", "## How it was made", "## Tolerance", "## How to replay it", "fmusim ", "fmuCheck.linux64 ",
                 f"OMSimulator {model}_replay.lua", "compare_result", description.guid):
        assert text in readme, text


def test_fmpy_validates_the_folders_as_test_fmus_of_the_cross_check(evidence, linked_evidence):
    for model in MODELS:
        assert validate_test_fmu(str(linked_evidence / model)) == [], model
        # the standalone FMUs carry their Python runtime: only the repository's 10 MB limit objects
        problems = validate_test_fmu(str(evidence / model))
        assert problems and all("larger than 10 MB" in p and p.startswith(str(evidence / model / f"{model}.fmu"))
                                for p in problems), problems


def test_linked_and_standalone_evidence_hold_the_same_data(evidence, linked_evidence):
    for model in MODELS:
        for suffix in ("_ref.csv", "_ref.opt", "_in.csv", "_replay.lua"):
            standalone, linked = evidence / model / f"{model}{suffix}", linked_evidence / model / f"{model}{suffix}"
            assert standalone.is_file() == linked.is_file()
            if standalone.is_file():
                assert standalone.read_bytes() == linked.read_bytes(), (model, suffix)


# ---------------------------------------------------------------------------- replayed, as the ReadMe says
@pytest.mark.parametrize("model", MODELS)
def test_fmpy_simulate_fmu_replays_the_evidence(evidence, model, tmp_path):
    folder = tmp_path / model
    shutil.copytree(evidence / model, folder)
    (code,) = _readme_commands(folder, "python")
    done = subprocess.run([sys.executable, "-c", code], check=False, cwd=folder, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    comparison = _check(folder / f"{model}_out.csv", folder)
    assert comparison.passed, comparison.summary()
    assert " match " in _compare_as_readme_says(folder)
    # FMPy's own cross-check criterion: no sample outside its band
    assert validate_result(read_csv(folder / f"{model}_out.csv"), read_csv(folder / f"{model}_ref.csv")) == 0


def test_fmpys_cross_check_passes_every_fmu(evidence, tmp_path, monkeypatch):
    fmus_dir = evidence.parents[len(LAYOUT) - 1] / "fmus"
    assert fmus_dir.joinpath(*LAYOUT[1:]) == evidence

    def simulate(options):
        # as python -m fmpy.cross_check --simulate does, with the output interval of the _ref.opt
        inputs = read_csv(options["input_filename"]) if "input_filename" in options else None
        return fmpy.simulate_fmu(options["fmu_filename"], validate=False, stop_time=options["stop_time"],
                                 output_interval=options["step_size"], input=inputs,
                                 output=options["output_variable_names"])

    # its result plot needs plotly, which is not installed here; the plot is no part of the verdict
    monkeypatch.setattr(fmpy_cross_check, "plot_result", lambda *args, **kwargs: None)
    fmpy_cross_check.cross_check(fmus_dir=str(fmus_dir), report=str(tmp_path / "report.html"),
                                 result_dir=str(tmp_path / "results"),
                                 simulate=simulate, tool_name="FMPy", tool_version=fmpy.__version__,
                                 skip=lambda options: False,
                                 readme=lambda: "FMPy's cross_check on quav-ftc conformance evidence\n")
    verdicts = {path.parent.name: path.name for path in (tmp_path / "results").rglob("*")
                if path.name in ("passed", "failed", "rejected")}
    assert verdicts == {model: "passed" for model in MODELS}
    report = (tmp_path / "report.html").read_text()
    # no red cell: the modelDescription validates, the options and CSVs read, the simulation runs
    assert 'class="label label-danger"' not in report and report.count('label-success">100 %') == len(MODELS)


def _omsimulator_complaints(report: str) -> list[str]:
    """OMSimulator's warning and error lines (it prints counts only when there are some)."""
    return re.findall(r"^(?:warning|error):.*$", report, re.MULTILINE)


def _bash_line(folder: Path, program: str) -> str:
    (line,) = [line for block in _readme_commands(folder, "bash") for line in block.splitlines()
               if line.startswith(program + " ")]
    return line


@pytest.mark.parametrize("program", ["fmusim", "fmuCheck.linux64", "OMSimulator"])
@pytest.mark.parametrize("model", MODELS)
def test_fmusim_the_checker_and_omsimulator_replay_the_evidence(evidence, model, program, tmp_path):
    tool(program)  # skips with the reason where the tool is missing
    folder = tmp_path / model
    shutil.copytree(evidence / model, folder)
    done = _run_readme_line(_bash_line(folder, program), folder)
    report = done.stdout + done.stderr
    assert done.returncode == 0, report[-3000:]
    if program == "fmuCheck.linux64":
        assert "0 Warning(s)" in report and "0 Error(s)" in report, report[-2000:]
    if program == "OMSimulator":
        assert not _omsimulator_complaints(report), report[-2000:]
    comparison = _check(folder / f"{model}_out.csv", folder)
    assert comparison.passed, f"{program}: {comparison.summary()}"
    assert " match " in _compare_as_readme_says(folder)


def _read_omsimulator_mat(path: Path) -> Trace:
    """A result file OMSimulator writes as .mat (the dsres layout: names, dataInfo, data_2 per time)."""
    mat = scipy.io.loadmat(str(path))
    width = max(len(name) for name in mat["name"])
    # 'binTrans': the name matrix is stored transposed, one name per column
    chars = np.array([list(row.ljust(width)) for row in mat["name"]])
    names = ["".join(column).rstrip("\x00 ") for column in chars.T]
    info, data = mat["dataInfo"], mat["data_2"]
    columns = {}
    for i, name in enumerate(names):
        if info[0, i] == 2:
            index = int(info[1, i])
            columns[name] = np.sign(index) * data[abs(index) - 1]
    return Trace(path, data[0], columns)


def test_omsimulator_runs_the_scenario_from_its_command_line(evidence, tmp_path):
    # the one FMU without inputs replays without a script: the ReadMe's command line, a .mat result
    # (every digit; OMSimulator's .csv prints 12)
    folder = tmp_path / "Scenario"
    shutil.copytree(evidence / "Scenario", folder)
    (command,) = re.findall(r"`(OMSimulator Scenario\.fmu [^`]*)`", (folder / "ReadMe.md").read_text())
    done = _run_readme_line(command, folder)
    report = done.stdout + done.stderr
    assert done.returncode == 0 and not _omsimulator_complaints(report), report[-2000:]
    reference = read_trace(folder / "Scenario_ref.csv")
    options = _options(folder)
    result = _read_omsimulator_mat(folder / "Scenario_out.mat")
    comparison = compare(aligned_outputs(result, reference), reference, options["RelTol"], options["AbsTol"])
    assert comparison.passed, comparison.summary()


def test_a_perturbed_reference_fails_the_evidence_comparison(evidence, tmp_path):
    folder = evidence / "FaultTolerantController"
    reference = read_trace(folder / "FaultTolerantController_ref.csv")
    result = write_trace(tmp_path / "out.csv", reference.time, reference.columns)  # a host that matches exactly
    assert _check(result, folder).passed
    reference.columns["U_Z"][300] *= 1.0 + 1e-6
    perturbed = write_trace(tmp_path / "out_perturbed.csv", reference.time, reference.columns)
    comparison = _check(perturbed, folder)
    assert not comparison.passed and comparison.channel == "U_Z" and comparison.time == 0.3


# ---------------------------------------------------------------------------- the command's errors
def test_cli_bad_input_is_one_line_naming_the_file(quadrotor_fmus, tmp_path):
    status, out, err = _cli(["conformance", "--out", str(tmp_path / "x"), "--fmus", str(tmp_path / "missing")])
    assert status == 2 and out == "" and err.count("\n") == 1 and "--fmus" in err and "missing" in err
    status, _, err = _cli(["conformance", "--out", str(tmp_path / "x"), "--fmus", str(tmp_path)])
    assert status == 2 and err.count("\n") == 1 and f"{tmp_path}/QuadrotorPlant.fmu: FMU not found" in err
    (tmp_path / "file").write_text("")
    status, _, err = _cli(["conformance", "--out", str(tmp_path / "file")])
    assert status == 2 and err.count("\n") == 1 and "--out" in err and "not a folder" in err
    wrong = tmp_path / "wrong"
    wrong.mkdir()
    for model in MODELS:  # a Scenario FMU under each name
        shutil.copyfile(quadrotor_fmus["Scenario"], wrong / f"{model}.fmu")
    status, _, err = _cli(["conformance", "--out", str(tmp_path / "y"), "--fmus", str(wrong)])
    assert status == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "QuadrotorPlant.fmu: its model identifier is 'Scenario', not 'QuadrotorPlant'" in err
    (wrong / "QuadrotorPlant.fmu").write_text("not a zip archive")
    status, _, err = _cli(["conformance", "--out", str(tmp_path / "z"), "--fmus", str(wrong)])
    assert status == 2 and err.count("\n") == 1 and "QuadrotorPlant.fmu: not a readable FMU" in err


# ---------------------------------------------------------------------------- parameter values for other hosts
def test_parameter_values_follow_the_modeldescription_type():
    # an Enumeration (the FMUs' selectors) is passed to a C host by its item's value, named or not
    items = [SimpleNamespace(name=name, value=str(k)) for k, name in enumerate(("adrc", "cc1", "cc2"), start=1)]
    enumeration = SimpleNamespace(name="controller", type="Enumeration", start="3",
                                  declaredType=SimpleNamespace(items=items))
    assert host_value_text(enumeration, "cc1") == "2" and host_value_text(enumeration, 2) == "2"
    assert is_start_value(enumeration, "cc2") and not is_start_value(enumeration, "adrc")
    with pytest.raises(ValueError, match="not an item"):
        host_value_text(enumeration, "cc9")
    string = SimpleNamespace(name="controller", type="String", start="cc2", declaredType=None)
    assert host_value_text(string, "cc1") == "cc1" and is_start_value(string, "cc2")
    real = SimpleNamespace(name="M", type="Real", start="2.0", declaredType=None)
    assert host_value_text(real, 2) == "2.0" and is_start_value(real, "2")
    boolean = SimpleNamespace(name="b", type="Boolean", start="true", declaredType=None)
    assert host_value_text(boolean, "1") == "true" and is_start_value(boolean, True)
