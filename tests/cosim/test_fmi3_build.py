"""``quav-ftc build --fmi-version 3 [--clocks step]``: FMI 3.0 FMUs and the .ssp with them, simulated by ``quav-ftc
simulate`` with the FMI 2.0 archive's results."""

from __future__ import annotations

import csv
import json
import zipfile

import pytest
from fmpy import read_model_description

from quav_ftc.cli import main
from quav_ftc.cosim.ssp_files import ssv_text
from quav_ftc.fmus.build import FMU_SLAVES, build_fmus


def test_build_fmi_version_3_writes_fmi3_fmus_and_archive(tmp_path, capsys):
    out = tmp_path / "build3"
    assert main(["build", "--linked", "--fmi-version", "3", "--out", str(out)]) == 0
    assert "(linked, FMI 3.0)" in capsys.readouterr().out
    for name in FMU_SLAVES:
        model = read_model_description(str(out / "fmus" / f"{name}.fmu"), validate=False)
        assert model.fmiVersion == "3.0" and model.coSimulation is not None, name
    with zipfile.ZipFile(out / "quav_ftc.ssp") as archive:
        for name in FMU_SLAVES:
            with archive.open(f"resources/{name}.fmu") as fmu:
                assert read_model_description(fmu, validate=False).fmiVersion == "3.0"
    controller = read_model_description(str(out / "fmus" / "FaultTolerantController.fmu"), validate=False)
    clocks = [v for v in controller.modelVariables if v.type == "Clock"]
    assert [(c.name, c.causality, c.intervalVariability) for c in clocks] == [("sample_clock", "input", "fixed")]
    assert controller.coSimulation.hasEventMode


def test_simulate_the_fmi3_archive_as_the_fmi2_one(fmi3_ssp, quadrotor_ssp, tmp_path):
    rows = {}
    for label, ssp in (("fmi2", quadrotor_ssp), ("fmi3", fmi3_ssp)):
        out = tmp_path / label
        assert main(["simulate", str(ssp), "--parameter-set", "adrc", "--stop-time", "0.5", "--no-figures",
                     "--out", str(out)]) == 0
        with open(out / "results.csv") as handle:
            rows[label] = list(csv.reader(handle))
        rows[label + " metrics"] = json.loads((out / "metrics.json").read_text())
    assert rows["fmi3"] == rows["fmi2"]
    assert rows["fmi3 metrics"] == rows["fmi2 metrics"]


def test_build_refuses_another_fmi_version(tmp_path, capsys):
    with pytest.raises(SystemExit) as refused:
        main(["build", "--fmi-version", "4", "--out", str(tmp_path)])
    assert refused.value.code == 2
    assert "--fmi-version: invalid choice: 4" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"fmi_version must be one of \(2, 3\), got 1"):
        build_fmus(tmp_path, fmi_version=1)


def test_build_fmi_version_3_clocks_step_writes_the_controller_without_its_clock(tmp_path, capsys):
    out = tmp_path / "build3step"
    assert main(["build", "--linked", "--fmi-version", "3", "--clocks", "step", "--out", str(out)]) == 0
    assert "(linked, FMI 3.0, the controller's clock as steps)" in capsys.readouterr().out
    with zipfile.ZipFile(out / "quav_ftc.ssp") as archive:
        for name in FMU_SLAVES:
            with archive.open(f"resources/{name}.fmu") as fmu:
                model = read_model_description(fmu, validate=False)
            assert model.fmiVersion == "3.0" and not [v for v in model.modelVariables if v.type == "Clock"], name


def test_build_refuses_a_bad_clocks_choice(tmp_path, capsys):
    with pytest.raises(SystemExit) as refused:
        main(["build", "--fmi-version", "3", "--clocks", "tick", "--out", str(tmp_path)])
    assert refused.value.code == 2
    assert "--clocks: invalid choice: 'tick'" in capsys.readouterr().err
    # FMI 2.0 has no clocks: refused before any FMU is built, in one line
    assert main(["build", "--linked", "--clocks", "clock", "--out", str(tmp_path / "b2")]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and "needs fmi_version=3 (--fmi-version 3): FMI 2.0 has no clocks" in error
    assert not list((tmp_path / "b2").rglob("*.fmu"))


def test_build_fmi3_checks_a_users_parameter_set_in_the_fmi3_fmus(tmp_path, capsys):
    bad = tmp_path / "bad.Controller.ssv"
    bad.write_text(ssv_text("bad", {"eso_substeps": 10**6}))
    out = tmp_path / "build3"
    assert main(["build", "--linked", "--fmi-version", "3", "--out", str(out), "--parameter-set", str(bad)]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1
    assert "parameter set 'bad'" in error and "Controller: fmi3GetFloat64 (initialisation) returned fmi3Error" in error
    assert "eso_substeps = 1000000: at most 10000" in error
    assert not (out / "quav_ftc.ssp").exists()
