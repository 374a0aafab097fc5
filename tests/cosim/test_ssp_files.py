"""The committed ssp/ files, the built archive, where its annotations stand, and the reporting of malformed
.ssd/.ssv files."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import pytest
import ssp_generate
from lxml import etree
from toy_system import CONNECTIONS, components, make_toy_ssp

from quav_ftc.core.vocabulary import CONTROLLERS, FAULT_CASES, PLANT_COUPLINGS
from quav_ftc.cosim.ssp_files import ssd_text, ssv_text, typed_text
from quav_ftc.cosim.system import (
    LEGACY_SAMPLED_ANNOTATION,
    NS,
    OMS_ANNOTATION,
    OMS_NAMESPACE,
    QF_NAMESPACE,
    SAMPLED_ANNOTATION,
    STEP_ANNOTATION,
    read_system,
)

REPO = Path(__file__).resolve().parents[2]


def test_committed_ssp_files_equal_the_generated_ones():
    generated = ssp_generate.generated_files()
    committed = {str(p.relative_to(REPO / "ssp")): p.read_text() for p in (REPO / "ssp").rglob("*.ss[dv]")}
    assert set(committed) == set(generated), "regenerate with: python3 tools/ssp_generate.py"
    for name, text in generated.items():
        assert committed[name] == text, f"ssp/{name} is stale: python3 tools/ssp_generate.py"


def test_sets_of_a_group_replace_each_other():
    # every set of a group gives the same parameters, so applying one after another replaces it
    sets = ssp_generate.parameter_sets()
    for group, (names, parts) in ssp_generate.GROUPS.items():
        for component in parts:
            keys = {name: set(sets[name][component]) for name in names}
            assert len({frozenset(k) for k in keys.values()}) == 1, (group, component)
    default = sets[ssp_generate.DEFAULT_SET]
    assert _choice(default["Controller"]["controller"], CONTROLLERS) == "cc2"
    assert _choice(default["Scenario"]["fault_case"], FAULT_CASES) == "constant"
    assert _choice(sets["rigid_body"]["Plant"]["coupling"], PLANT_COUPLINGS) == "rigid_body"
    assert _choice(sets["rotors"]["Plant"]["coupling"], PLANT_COUPLINGS) == "rotors"


def _choice(value, items) -> str:
    """A selector's value as its item name: the name, or its FMI Enumeration value (1..N in vocabulary order)."""
    return value if isinstance(value, str) else items[value - 1]


def test_built_archive_is_schema_valid_for_fmpy_and_complete(quadrotor_ssp):
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(quadrotor_ssp), validate=True)  # FMPy's schema check of the SSD and every bound .ssv
    assert [c.name for c in ssd.system.elements] == ["Scenario", "Controller", "Plant"]
    assert not ssd.system.connectors  # component-to-component only
    system = read_system(quadrotor_ssp)
    assert system.step_size == 1e-3 and system.stop_time == 50.0
    assert [c.name for c in system.components if c.sampled] == ["Controller"]
    assert len(system.connections) == 12 + 12 + 8 + 7 + 12
    assert set(system.parameter_sets) == {"default", "table1", "rigid_body", "rotors", "adrc", "cc1", "cc2", "none",
                                          "constant", "time_varying"}
    with zipfile.ZipFile(quadrotor_ssp) as zf:
        names = set(zf.namelist())
    assert {"resources/QuadrotorPlant.fmu", "resources/FaultTolerantController.fmu", "resources/Scenario.fmu"} <= names


def test_annotations_stand_where_every_engine_accepts_them(quadrotor_ssp):
    # OMSimulator refuses a Component with Annotations and imports a system only when its first
    # annotation is OMSimulator's own (quav_ftc/cosim/ssp_files.py); ours follow it
    with zipfile.ZipFile(quadrotor_ssp) as zf:
        ssd = etree.fromstring(zf.read("SystemStructure.ssd"))
    assert ssd.findall("ssd:System/ssd:Elements/ssd:Component/ssd:Annotations", NS) == []
    assert ssd.find("ssd:Annotations", NS) is None  # OMSimulator refuses the root's Annotations too
    annotations = ssd.findall("ssd:System/ssd:Annotations/ssc:Annotation", NS)
    assert [a.get("type") for a in annotations] == [OMS_ANNOTATION, SAMPLED_ANNOTATION]
    oms = {"oms": OMS_NAMESPACE}
    master = annotations[0].find("oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", oms)
    assert master.attrib == {"description": "oms-ma", "stepSize": "0.001", "relativeTolerance": "0.0001"}
    assert [c.get("name") for c in annotations[1].iter(f"{{{QF_NAMESPACE}}}Component")] == ["Controller"]
    step = ssd.findall("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation", NS)
    assert [a.get("type") for a in step] == [STEP_ANNOTATION]


def test_oms_step_is_written_in_decimal_notation():
    # OMSimulator's schema types stepSize xs:decimal, which has no exponent
    text = ssd_text("toy", components(), CONNECTIONS, stop_time=1.0, step_size=1e-5)
    assert 'stepSize="0.00001"' in text and 'stepSize="1e-05"' in text  # OMSimulator's, then ours


def test_earlier_component_level_sampled_marker_is_still_honoured(tmp_path, toy_fmus):
    # archives written before the marker moved to the system carry it on the component
    text = _ssd(components=components(sampled=False))
    assert SAMPLED_ANNOTATION not in text
    end = text.index("</ssd:Component>", text.index('<ssd:Component name="Ctl"'))
    marker = f'<ssd:Annotations><ssc:Annotation type="{LEGACY_SAMPLED_ANNOTATION}"/></ssd:Annotations>\n      '
    system = read_system(make_toy_ssp(tmp_path / "legacy.ssp", toy_fmus, ssd=text[:end] + marker + text[end:]))
    assert [c.name for c in system.components if c.sampled] == ["Ctl"]


def _ssd(**changes) -> str:
    return ssd_text("toy", changes.get("components", components()), changes.get("connections", CONNECTIONS),
                    stop_time=1.0, step_size=0.1)


def _error(tmp_path, toy_fmus, ssd=None, resources=None) -> str:
    path = make_toy_ssp(tmp_path / "bad.ssp", toy_fmus, ssd=ssd, resources=resources)
    with pytest.raises(ValueError) as info:
        read_system(path)
    return str(info.value)


@pytest.mark.parametrize("mutate, expected", [
    # schema violation (the connector kind is an enumeration): FMPy's schema check, with the line
    (lambda s: s.replace('kind="output"', 'kind="out"', 1),
     r"bad.ssp:SystemStructure.ssd: not valid against the SSP 1.0 schema SystemStructureDescription.xsd: "
     r"line \d+: Element 'Connector', attribute 'kind'[^\n]*$"),
    (lambda s: s.replace("<ssd:Elements>", "<ssd:Elements", 1), r"not well-formed XML"),
    (lambda s: s.replace('endConnector="y"', 'endConnector="yy"'),
     r"SystemStructure.ssd: line \d+: <Connection> Plant.x -> Ctl.yy: Ctl has no input connector 'yy'"),
    (lambda s: s.replace('startElement="Plant"', 'startElement="Plnt"'),
     r"line \d+: <Connection> Plnt.x -> Ctl.y: no component named 'Plnt'"),
    (lambda s: s.replace('source="resources/Integrator.fmu"', 'source="resources/Missing.fmu"'),
     r"line \d+: <Component> 'Plant': source 'resources/Missing.fmu' is not in the archive"),
    (lambda s: s.replace('<ssd:Elements>', '<ssd:Connectors><ssd:Connector name="out" kind="output"/></ssd:Connectors>'
                         '<ssd:Elements>', 1),
     r"line \d+: <Connectors>: system-level connectors are not supported"),
    (lambda s: s.replace('<qf:Component name="Ctl"/>', '<qf:Component name="Ctrl"/>'),
     r"line \d+: <Component> 'Ctrl': org.quav-ftc.sampled-components names no component of the system"),
    (lambda s: s.replace('<qf:SampledComponents xmlns:qf="urn:quav-ftc:ssp">', '<qf:Sampled xmlns:qf="urn:quav-ftc:ssp">')
                .replace('</qf:SampledComponents>', '</qf:Sampled>'),
     r"line \d+: <Annotation> org.quav-ftc.sampled-components: expected <SampledComponents> in namespace urn:quav-ftc:ssp"),
])
def test_malformed_ssd_names_file_and_element(tmp_path, toy_fmus, mutate, expected):
    message = _error(tmp_path, toy_fmus, ssd=mutate(_ssd()))
    assert re.search(expected, message, re.S), message


def test_unconnected_and_doubly_driven_inputs_are_reported(tmp_path, toy_fmus):
    message = _error(tmp_path, toy_fmus, ssd=_ssd(connections=CONNECTIONS[:-1]))
    assert "input connector Plant.d is not connected" in message
    message = _error(tmp_path, toy_fmus, ssd=_ssd(connections=CONNECTIONS + [("Ctl", "u", "Plant", "d")]))
    assert "Ctl.u -> Plant.d: Plant.d is already driven by Source.r" in message


def test_malformed_ssv_names_the_file_and_parameter(tmp_path, toy_fmus):
    text = ssv_text("default", {"kp": 1.0}).replace('value="1.0"', 'value="fast"')
    message = _error(tmp_path, toy_fmus, resources={"resources/default.Ctl.ssv": text.encode()})
    assert "resources/default.Ctl.ssv: not valid against the SSP 1.0 schema SystemStructureParameterValues.xsd" in message
    text = ssv_text("default", {"kp": 1.0}).replace('value="1.0"', 'value="INF"')
    message = _error(tmp_path, toy_fmus, resources={"resources/default.Ctl.ssv": text.encode()})
    assert "resources/default.Ctl.ssv: line 4: <Parameter> 'kp': value 'INF' is not finite" in message


def test_not_an_archive(tmp_path):
    (tmp_path / "x.ssp").write_text("no zip")
    with pytest.raises(ValueError, match=r"x.ssp: not an .ssp \(zip\) archive"):
        read_system(tmp_path / "x.ssp")
    with pytest.raises(ValueError, match="no such file"):
        read_system(tmp_path / "missing.ssp")


def test_each_variant_binds_default_merged_with_its_set(quadrotor_ssp, tmp_path):
    # <set>.ssd is SystemStructure.ssd with each component the set covers bound inline to default + set
    # (the set's values win), the others to resources/default.<Component>.ssv; read as an archive's own
    # SSD (our reader: schema, wiring, bindings) it gives the parameters our master runs for --parameter-set
    from quav_ftc.system.quadrotor import variant_names

    sets = ssp_generate.parameter_sets()
    default = read_system(quadrotor_ssp)
    assert sorted(variant_names()) == sorted(n for names, _ in ssp_generate.GROUPS.values() for n in names)
    with zipfile.ZipFile(quadrotor_ssp) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    for name in variant_names():
        text = members[f"{name}.ssd"].decode()
        assert etree.fromstring(text.encode()).get("name") == name  # OMSimulator's variant name
        archive = tmp_path / f"{name}.ssp"
        with zipfile.ZipFile(archive, "w") as zf:
            for member, data in members.items():
                zf.writestr(member, text if member == "SystemStructure.ssd" else data)
        system = read_system(archive)
        assert system.connections == default.connections and system.step_size == default.step_size
        for component in system.components:
            assert len(component.bindings) == 1
            values = {p.name: (p.type, p.value) for p in component.bindings[0].parameters}
            expected = {**sets["default"][component.name], **sets[name].get(component.name, {})}
            assert values == {k: typed_text(v) for k, v in expected.items()}, (name, component.name)
            if component.name not in sets[name]:
                assert component.bindings[0].source == f"resources/default.{component.name}.ssv"
