"""`quav-ftc build --parameter-set FILE.ssv ...`: a user's own parameter sets packed into the archive,
each file checked (name, schema, parameters, values) with an error that names it."""

from __future__ import annotations

import zipfile

import pytest

from quav_ftc.cli import main
from quav_ftc.cosim.master import CoSimulation
from quav_ftc.cosim.ssp_files import ssv_text
from quav_ftc.system.archive import build_ssp


def write_set(folder, file_name: str, values: dict):
    path = folder / file_name
    path.write_text(ssv_text(file_name[:-len(".ssv")], values))
    return path


def test_own_sets_are_packed_and_applied_by_name(quadrotor_fmus, tmp_path):
    scenario = write_set(tmp_path, "x_fault.Scenario.ssv", {"fault_onset": 0.02, "fault_value_X": 0.3})
    controller = write_set(tmp_path, "x_fault.Controller.ssv", {"controller": "adrc"})
    archive = build_ssp(tmp_path / "build", quadrotor_fmus, [scenario, controller])
    with zipfile.ZipFile(archive) as zf:
        assert {"resources/x_fault.Scenario.ssv", "resources/x_fault.Controller.ssv"} <= set(zf.namelist())
    with CoSimulation(archive, ["x_fault"]) as cosim:
        run = cosim.run(stop_time=0.05, step_size=1e-3)
        assert cosim.components["Controller"].applied["controller"] == "adrc"
    rho_x = run.column("Scenario.rho_X")
    assert rho_x[0] == 1.0 and rho_x[-1] == 0.3


@pytest.mark.parametrize("file_name, content, message", [
    ("x_fault.ssv", {"fault_onset": 1.0}, "is named <set>.<Component>.ssv"),
    ("x.Motor.ssv", {"fault_onset": 1.0}, "is named <set>.<Component>.ssv"),
    ("cc2.Controller.ssv", {"controller": "adrc"}, "the project already has a parameter set 'cc2'"),
    ("x.Plant.ssv", {"J9": 1.0}, "x.Plant.ssv: parameter 'J9': Plant has no variable of that name"),
    ("x.Scenario.ssv", {"fault_onset": "late"}, "parameter 'fault_onset': given as String, but Scenario.fault_onset is Real"),
    ("x.Plant.ssv", {"X": 1.0}, "parameter 'X': Plant.X is a continuous output, not a settable parameter"),
    ("x.Controller.ssv", {"controller": "cc3"}, "parameter 'controller': 'cc3' is not an item of the Enumeration "
                                                "Controller: choose one of adrc (1), cc1 (2), cc2 (3)"),
    ("x.Controller.ssv", {"controller": 4}, "parameter 'controller': '4' is not an item of the Enumeration Controller"),
    ("x.Controller.ssv", {"M": 0.0}, "parameter set 'x' ("),
    ("x.Scenario.ssv", "<not xml", "x.Scenario.ssv: not well-formed XML"),
    ("x.Scenario.ssv", '<?xml version="1.0"?><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
                       'SystemStructureParameterValues" version="1.0"/>', "not valid against the SSP 1.0 schema"),
])
def test_a_bad_parameter_file_is_refused_with_its_name_and_no_archive_is_left(quadrotor_fmus, tmp_path, file_name,
                                                                              content, message):
    path = tmp_path / file_name
    if isinstance(content, str):
        path.write_text(content)
    else:
        write_set(tmp_path, file_name, content)
    with pytest.raises(ValueError) as error:
        build_ssp(tmp_path / "build", quadrotor_fmus, [path])
    assert message in str(error.value) and file_name in str(error.value)
    assert not (tmp_path / "build" / "quav_ftc.ssp").exists()


def test_a_refused_value_names_the_fmu_reason(quadrotor_fmus, tmp_path):
    path = write_set(tmp_path, "x.Controller.ssv", {"controller": "cc3"})
    with pytest.raises(ValueError, match="cc3") as error:
        build_ssp(tmp_path / "build", quadrotor_fmus, [path])
    assert "choose one of" in str(error.value)


def test_the_command_line_reports_a_bad_file_on_one_line(tmp_path, capsys):
    missing = tmp_path / "gone.Scenario.ssv"
    assert main(["build", "--out", str(tmp_path / "b"), "--parameter-set", str(missing)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "gone.Scenario.ssv: cannot read the parameter set" in err
