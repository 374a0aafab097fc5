"""Random mutations of the committed SSD and .ssv files (Hypothesis): each archive is either read or
refused with one ValueError naming the archive (and the member), never another exception or a hang.

The archive is packed with :func:`quav_ftc.cosim.ssp_files.pack_ssp` from ``ssp/SystemStructure.ssd``
and ``ssp/parameters/*.ssv`` (as ``resources/<set>.<Component>.ssv``), the FMUs stand-in bytes:
:func:`quav_ftc.cosim.system.read_system` only checks that a component's source is in the archive.
Mutations: an attribute changed (to odd numbers, other types' names, text) or deleted, an element
deleted or duplicated, the text truncated.
"""

from __future__ import annotations

from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lxml import etree

from quav_ftc.cosim.ssp_files import pack_ssp
from quav_ftc.cosim.system import read_system

ROOT = Path(__file__).resolve().parents[2] / "ssp"
SSD = (ROOT / "SystemStructure.ssd").read_bytes()
SSVS = {f"resources/{path.name}": path.read_bytes() for path in sorted((ROOT / "parameters").glob("*.ssv"))}
FMUS = {f"resources/{name}.fmu": b"not read" for name in ("Scenario", "FaultTolerantController", "QuadrotorPlant")}
#: The SSV the mutation of an .ssv targets: a bound one (default) and an extra set.
SSV_TARGETS = ["resources/default.Controller.ssv", "resources/default.Plant.ssv", "resources/default.Scenario.ssv",
               "resources/adrc.Controller.ssv", "resources/rigid_body.Plant.ssv"]
ODD_TEXT = st.one_of(
    st.sampled_from(["", "-1", "0", "1e7", "1e400", "-1e400", "NaN", "INF", "-0", "Real", "Integer", "String",
                     "Boolean", "input", "output", "parameter", "true", "x", "resources/none.fmu", "../escape",
                     "application/x-fmu-sharedlibrary", "1.0", "0.001", "2.5e-324"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-2**70, 2**70).map(str),
    st.text(max_size=6),
)
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
TYPE_NAMES = ["Real", "Integer", "Boolean", "String", "Enumeration", "Binary"]


def _xml_safe(text: str) -> str:
    return "".join(c for c in text if c in "\t\n\r" or (" " <= c <= "\ud7ff") or ("\ue000" <= c <= "\ufffd"))


@st.composite
def mutated(draw, data: bytes) -> bytes:
    """``data`` (an XML document) with one to three mutations, or truncated."""
    if draw(st.integers(0, 9)) == 0:
        return data[:draw(st.integers(0, len(data) - 1))]
    root = etree.fromstring(data)
    for _ in range(draw(st.integers(1, 3))):
        elements = [e for e in root.iter() if isinstance(e.tag, str)]
        element = draw(st.sampled_from(elements))
        action = draw(st.sampled_from(["set", "set", "delete attribute", "delete", "duplicate", "retype"]))
        attributes = list(element.attrib)
        if action in ("set", "delete attribute") and attributes:
            name = draw(st.sampled_from(attributes))
            if action == "set":
                element.set(name, _xml_safe(draw(ODD_TEXT)))
            else:
                del element.attrib[name]
        elif action == "delete" and element.getparent() is not None:
            element.getparent().remove(element)
        elif action == "duplicate" and element.getparent() is not None:
            element.addnext(etree.fromstring(etree.tostring(element)))
        elif action == "retype":
            qname = etree.QName(element)
            if qname.localname in TYPE_NAMES:
                element.tag = etree.QName(qname.namespace, draw(st.sampled_from(TYPE_NAMES))).text
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8")


def _read_or_one_line(tmp_path_factory, ssd: bytes, resources: dict) -> bool:
    folder = tmp_path_factory.mktemp("fuzz")
    archive = pack_ssp(folder / "fuzz.ssp", ssd.decode("utf-8", "replace"), {**FMUS, **SSVS, **resources})
    try:
        system = read_system(archive)
    except ValueError as exc:
        text = str(exc)
        assert text.startswith(str(archive)) and "\n" not in text, text
        return False
    assert system.components
    return True


def test_the_committed_files_are_read(tmp_path_factory):
    assert _read_or_one_line(tmp_path_factory, SSD, {})


@FUZZ
@given(ssd=mutated(SSD))
def test_a_mutated_ssd_is_read_or_refused_in_one_line(tmp_path_factory, ssd):
    _read_or_one_line(tmp_path_factory, ssd, {})


@FUZZ
@given(member=st.sampled_from(SSV_TARGETS), data=st.data())
def test_a_mutated_ssv_is_read_or_refused_in_one_line(tmp_path_factory, member, data):
    ssv = data.draw(mutated(SSVS[member]))
    _read_or_one_line(tmp_path_factory, SSD, {member: ssv})
