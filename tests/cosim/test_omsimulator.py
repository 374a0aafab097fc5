"""The .ssp as quav-ftc build writes it, run unmodified by OMSimulator (OpenModelica's SSP engine, v3.0.0).

OMSimulator's ``oms-ma`` master is Jacobi with an initialisation pass, like ecos: it equals our
Jacobi run except for its clock. It counts time as ``t += h`` and steps each FMU by
``h = t_next - t``, so from about t = 10 ms the FMUs see times and steps that differ from ours
in the last bits (through t = 8 ms its states are bit-identical to ours, checked on its .mat result).
The Controller's sign-switching laws carry such differences on, as with libcosim's nanosecond
clock. Measured over 1 s at 1 ms, for the linked and the standalone archive alike: largest
|difference| 4.6e-11 (on phi_dot, whose scale is 9.1), largest relative to each state's scale
5.1e-12; the CSV keeps 12 significant digits, about as much again. Pinned at 1e-10 relative
(20 times the measurement), far below the one-step delay (relative 1.1 against our Gauss-Seidel run).
"""

from __future__ import annotations

import re
import zipfile

import numpy as np
import pytest
from fmi_tools import tool
from lxml import etree

from quav_ftc.core.vocabulary import STATE_NAMES
from quav_ftc.cosim.master import CoSimulation
from quav_ftc.cosim.system import NS, OMS_ANNOTATION, OMS_NAMESPACE, SSD_NAME
from quav_ftc.system import engines

STOP, STEP = 1.0, 1e-3
#: Largest |OMSimulator - our Jacobi run| / max|state| over the 12 plant states (module docstring).
RELATIVE_TOLERANCE = 1e-10
#: OMSimulator 3.0 sets only ssv:Real, ssv:Integer and ssv:Boolean parameters; each other one is this line.
DROPPED_PARAMETER = "Failed to import ssv:Parameter:Unknown ParameterBinding-type"


def _bound_parameter_kinds(ssp) -> list:
    """The value element (Real, Integer, String ...) of every parameter of the sets the SSD binds."""
    kinds = []
    with zipfile.ZipFile(ssp) as zf:
        ssd = etree.fromstring(zf.read(SSD_NAME))
        for binding in ssd.iterfind(".//ssd:ParameterBinding", NS):
            ssv = etree.fromstring(zf.read(binding.get("source")))
            for parameter in ssv.iterfind("ssv:Parameters/ssv:Parameter", NS):
                kinds += [etree.QName(child).localname for child in parameter if isinstance(child.tag, str)]
    return kinds


@pytest.fixture(scope="module", params=["quadrotor_ssp", "standalone_ssp"])
def archive(request):
    return request.getfixturevalue(request.param)


@pytest.fixture(scope="module")
def omsimulator_run(archive, tmp_path_factory):
    return engines.run_omsimulator(archive, STOP, STEP, tmp_path_factory.mktemp("omsimulator"),
                                   executable=tool("OMSimulator"))


@pytest.fixture(scope="module")
def ours(archive):
    runs = {}
    for algorithm in ("jacobi", "gauss-seidel"):
        with CoSimulation(archive, algorithm=algorithm) as cosim:
            runs[algorithm] = cosim.run(stop_time=STOP, step_size=STEP)
    return runs


def test_omsimulator_equals_our_jacobi_master_up_to_its_clock(omsimulator_run, ours):
    assert omsimulator_run.states.shape == (1001, 12)
    np.testing.assert_allclose(omsimulator_run.labels, omsimulator_run.t, rtol=0, atol=1e-12)
    jacobi = engines.plant_states(ours["jacobi"])
    scale = np.abs(jacobi).max(axis=0)
    relative = np.abs(omsimulator_run.states - jacobi).max(axis=0) / scale
    assert relative.max() <= RELATIVE_TOLERANCE, dict(zip(STATE_NAMES, relative))
    # and it is not the sampled-data loop: the one-step delay shows
    assert engines.difference(omsimulator_run, ours["gauss-seidel"]) > 1e-3


def test_omsimulator_log_has_no_error_for_the_default_set(omsimulator_run, archive):
    lines = omsimulator_run.log.splitlines()
    errors = [line for line in lines if line.startswith("error:")]
    unexpected = [line for line in errors if DROPPED_PARAMETER not in line]
    assert not unexpected, "\n".join(unexpected)
    # The only error lines tolerated: one per ssv:String of the bound sets (OMSimulator cannot set a
    # String parameter; every String of the default set equals the FMU's start value, so the run is
    # unaffected). None is tolerated once the sets have no String, and an ssv:Enumeration is not
    # tolerated (OMSimulator 3.0 drops those as well; ssv:Integer reaches an FMI Enumeration).
    assert len(errors) == _bound_parameter_kinds(archive).count("String"), "\n".join(errors)
    # it prints its counts ("info:    0 warnings", "info:    N errors") only when there is one to print
    summary = [line for line in lines if re.fullmatch(r"info:\s+\d+ (errors|warnings)", line)]
    assert summary in ([], ["info:    0 warnings", f"info:    {len(errors)} errors"]), summary


def test_omsimulator_annotation_is_valid_for_its_schema(quadrotor_ssp):
    schema_file = tool("OMSimulator").resolve().parent.parent / "share" / "OMSimulator" / "schema" / "oms.xsd"
    if not schema_file.is_file():
        pytest.skip(f"{schema_file}: OMSimulator's schema is not beside the program")
    with zipfile.ZipFile(quadrotor_ssp) as zf:
        ssd = etree.fromstring(zf.read(SSD_NAME))
    annotations = ssd.findall("ssd:System/ssd:Annotations/ssc:Annotation", NS)
    assert annotations[0].get("type") == OMS_ANNOTATION  # OMSimulator reads only the first one
    information = annotations[0].find("oms:Annotations/oms:SimulationInformation", {"oms": OMS_NAMESPACE})
    schema = etree.XMLSchema(etree.parse(str(schema_file)))
    assert schema.validate(information), schema.error_log
    assert engines.omsimulator_step_size(quadrotor_ssp) == STEP


def test_run_omsimulator_refuses_another_step(quadrotor_ssp, tmp_path):
    # OMSimulator steps at the SSD's oms:FixedStepMaster step; its --stepSize does not apply to an .ssp
    with pytest.raises(ValueError, match=r"steps at the SSD's oms:FixedStepMaster stepSize 0.001, not 0.002"):
        engines.run_omsimulator(quadrotor_ssp, STOP, 2e-3, tmp_path, executable="/nonexistent/OMSimulator")


# --------------------------------------------------------------------------------------------
# Every shipped parameter set through its SSP variant (<set>.ssd in the archive's root)

#: Largest relative |OMSimulator variant - our Jacobi run with --parameter-set| (measured 4.8e-12 to
#: 5.1e-12 over 1 s for every set, 3.1e-10 over 25.2 s for the fault cases); pinned at 1e-9.
VARIANT_RELATIVE_TOLERANCE = 1e-9
#: The fault-case sets differ only from the fault onset (25 s) on: run them past it.
FAULT_CASE_STOP = 25.2


def _variant_stop(name) -> float:
    return FAULT_CASE_STOP if name in ("none", "constant", "time_varying") else STOP


def test_archive_has_one_variant_per_shipped_set(quadrotor_ssp):
    from quav_ftc.system.quadrotor import variant_names

    assert sorted(variant_names()) == sorted(["table1", "rigid_body", "rotors", "adrc", "cc1", "cc2", "none",
                                              "constant", "time_varying"])
    with zipfile.ZipFile(quadrotor_ssp) as zf:
        roots = sorted(n for n in zf.namelist() if "/" not in n)
    assert roots == sorted([SSD_NAME] + [f"{name}.ssd" for name in variant_names()])


@pytest.mark.parametrize("parameter_set", ["table1", "rigid_body", "rotors", "adrc", "cc1", "cc2", "none",
                                           "constant", "time_varying"])
def test_omsimulator_runs_each_set_through_its_variant(quadrotor_ssp, parameter_set, tmp_path):
    stop = _variant_stop(parameter_set)
    oms = engines.run_omsimulator(quadrotor_ssp, stop, STEP, tmp_path, executable=tool("OMSimulator"),
                                  variant=parameter_set)
    steps = int(round(stop / STEP))
    assert oms.states.shape == (steps + 1, 12)
    assert not [line for line in oms.log.splitlines() if line.startswith(("error:", "warning:"))], oms.log
    runs = {}
    for sets in ([parameter_set], []):
        with CoSimulation(quadrotor_ssp, sets, algorithm="jacobi") as cosim:
            runs[tuple(sets)] = engines.plant_states(cosim.run(stop_time=stop, step_size=STEP))
    ours = runs[(parameter_set,)]
    relative = np.abs(oms.states - ours).max(axis=0) / np.abs(ours).max(axis=0)
    assert relative.max() <= VARIANT_RELATIVE_TOLERANCE, dict(zip(STATE_NAMES, relative))
    # and the variant ran the set, not the default: every set but those inside default differs from it
    default = runs[()]
    differs = (np.abs(oms.states - default).max(axis=0) / np.abs(default).max(axis=0)).max()
    if parameter_set in ("table1", "cc2", "constant"):  # default = table1 + cc2 + constant
        assert differs <= VARIANT_RELATIVE_TOLERANCE
    else:
        assert differs > 1e-6, differs


def test_run_omsimulator_reports_an_unknown_variant(quadrotor_ssp, tmp_path):
    with pytest.raises(RuntimeError, match="failed"):
        engines.run_omsimulator(quadrotor_ssp, 0.01, STEP, tmp_path, executable=tool("OMSimulator"), variant="nosuch")
