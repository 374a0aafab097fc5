"""Reading an .ssp archive into a checked description of the co-simulation.

The SSD is schema-checked against the SSP 1.0 XSDs that FMPy ships (:func:`fmpy.ssp.ssd.read_ssd`,
every .ssv with :func:`fmpy.ssp.ssd.read_ssv`); on top of the schema this module checks what the
master and the independent engines (ecos, libcosim, FMPy's ``simulate_ssp``, OMSimulator) need, and
reports a violation with the file and the offending element (line number and tag):

- one flat system of FMU components (no nested systems, no signal dictionaries);
- no system-level connectors: every connection joins an output connector of one component to an
  input connector of another; no LinearTransformation or other mapping on a connection;
- every input connector is connected exactly once (FMPy's ``simulate_ssp`` crashes or miswires
  otherwise);
- a component the system's ``org.quav-ftc.sampled-components`` annotation names is a sampled block
  (the master's evaluation order depends on it; other engines ignore the annotation); the annotation
  stands on the system, not on the component, because OMSimulator refuses a Component with
  Annotations (:mod:`quav_ftc.cosim.ssp_files`). A component-level ``org.quav-ftc.sampled-component``
  annotation, written by earlier versions, is still honoured;
- every component ``source`` and every parameter-binding ``source`` is a file in the archive;
  parameter bindings are component-level, without ``prefix`` or ParameterMapping.

Parameter sets
--------------
Besides the sets the SSD binds, an archive may carry further ``resources/<set>.<Component>.ssv``
files: the parameter set ``<set>`` is every such file, each applied to its component after the
SSD's own bindings (:meth:`SystemDescription.parameter_set`).
"""

from __future__ import annotations

import math
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from fmpy.ssp.ssd import validate_tree
from lxml import etree

from quav_ftc.cosim.values import PARAMETER_TYPES

SSD_NAME = "SystemStructure.ssd"
NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
#: Namespace of the elements inside our annotations.
QF_NAMESPACE = "urn:quav-ftc:ssp"
#: Annotation type of the DefaultExperiment annotation that carries the communication step size:
#: ``<qf:FixedStepMaster stepSize="..."/>``.
STEP_ANNOTATION = "org.quav-ftc.fixed-step-master"
#: Annotation type of the system annotation that names the sampled components (quav_ftc.cosim.master,
#: "Evaluation order"): ``<qf:SampledComponents><qf:Component name="..."/>...</qf:SampledComponents>``.
SAMPLED_ANNOTATION = "org.quav-ftc.sampled-components"
#: The component-level marker earlier versions wrote (read, never written: OMSimulator refuses it).
LEGACY_SAMPLED_ANNOTATION = "org.quav-ftc.sampled-component"
#: OMSimulator's system annotation (``oms:SimulationInformation``: master algorithm and step).
OMS_ANNOTATION = "org.openmodelica"
OMS_NAMESPACE = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"


@dataclass(frozen=True)
class Parameter:
    """One parameter value of a parameter set: the FMU variable ``name``, its type and value (text)."""
    name: str
    type: str
    value: str


@dataclass(frozen=True)
class ParameterBinding:
    """The parameter values one .ssv file (or inline set) gives one component."""
    source: str
    parameters: tuple


@dataclass(frozen=True)
class Connection:
    """``start_element.start_connector`` (an output) drives ``end_element.end_connector`` (an input)."""
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str


@dataclass
class ComponentDescription:
    """One FMU component: its name, the FMU file inside the archive, its connectors and bindings."""
    name: str
    source: str
    inputs: list = field(default_factory=list)
    outputs: list = field(default_factory=list)
    bindings: list = field(default_factory=list)
    #: Named by the system's :data:`SAMPLED_ANNOTATION`: its outputs after ``doStep(t, h)`` hold over ``[t, t + h)``.
    sampled: bool = False


@dataclass
class SystemDescription:
    """A checked .ssp: components in SSD order, connections, default experiment, extra parameter sets."""
    path: Path
    name: str
    components: list
    connections: list
    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None
    #: ``{set name: {component name: ParameterBinding}}`` of the archive's ``<set>.<Component>.ssv`` files.
    parameter_sets: dict = field(default_factory=dict)

    def component(self, name: str) -> ComponentDescription:
        for component in self.components:
            if component.name == name:
                return component
        raise ValueError(f"{self.path}: no component named {name!r}")

    def parameter_set(self, name: str) -> dict:
        """``{component: ParameterBinding}`` of the named extra parameter set."""
        if name not in self.parameter_sets:
            known = ", ".join(sorted(self.parameter_sets)) or "none"
            raise ValueError(f"{self.path}: no parameter set {name!r} (resources/{name}.<Component>.ssv); "
                             f"the archive has: {known}")
        return self.parameter_sets[name]


def _file(path, member: str) -> str:
    """``archive:member``, or the file alone for a file outside an archive (``member`` empty)."""
    return f"{path}:{member}" if member else str(path)


def _where(path, member: str, element) -> str:
    tag = etree.QName(element).localname
    return f"{_file(path, member)}: line {element.sourceline}: <{tag}>"


def _schema_check(archive: Path, member: str, root, schema: str) -> None:
    try:
        validate_tree(root, schema)
    except Exception as exc:  # FMPy raises a bare Exception with every schema error in the message
        raise ValueError(f"{_file(archive, member)}: not valid against the SSP 1.0 schema {schema}: "
                         f"{_schema_errors(str(exc))}") from None


def _schema_errors(text: str) -> str:
    """FMPy's schema message (a title line, then one ``ERROR (line L, column C): ...`` line per error) as one line.

    The first error with its line, namespaces shortened (``{uri}Connector`` -> ``Connector``), and
    how many more there are.
    """
    errors = [" ".join(line.split()) for line in text.splitlines()[1:] if line.strip()] or [" ".join(text.split())]
    first = re.sub(r"\{(?:https?|urn):[^}]*\}", "", errors[0])
    first = re.sub(r"^ERROR \(line (\d+), column \d+\): ", r"line \1: ", first)
    return first + (f" (and {len(errors) - 1} more schema errors)" if len(errors) > 1 else "")


def _parse(archive: Path, zf: zipfile.ZipFile, member: str):
    try:
        data = zf.read(member)
    except KeyError:
        raise ValueError(f"{archive}: the archive has no {member}") from None
    try:
        return etree.fromstring(data)
    except etree.XMLSyntaxError as exc:
        raise ValueError(f"{archive}:{member}: not well-formed XML: {exc}") from None


def read_parameter_values(archive: Path, zf: zipfile.ZipFile, member: str) -> ParameterBinding:
    """Schema-check and read one .ssv member of the archive."""
    root = _parse(archive, zf, member)
    _schema_check(archive, member, root, "SystemStructureParameterValues.xsd")
    return ParameterBinding(member, _parameters_of(archive, member, root))


def read_parameter_file(path) -> ParameterBinding:
    """Schema-check and read a .ssv file outside an archive (a user's parameter set).

    Raises
    ------
    ValueError
        Missing or unreadable file, not well-formed XML, a schema violation, or a parameter the
        checks of :func:`read_parameter_values` refuse; the message names the file and the element.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the parameter set ({exc.strerror or exc})") from None
    try:
        root = etree.fromstring(data)
    except etree.XMLSyntaxError as exc:
        raise ValueError(f"{path}: not well-formed XML: {exc}") from None
    _schema_check(path, "", root, "SystemStructureParameterValues.xsd")
    return ParameterBinding(str(path), _parameters_of(path, "", root))


def _parameters_of(archive, member, parameter_set) -> tuple:
    parameters = []
    seen = set()
    for p in parameter_set.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        typed = [child for child in p if etree.QName(child).localname in PARAMETER_TYPES]
        if len(typed) != 1:
            kinds = sorted({etree.QName(c).localname for c in p if isinstance(c.tag, str)})
            raise ValueError(f"{_where(archive, member, p)} {name!r}: only one of {PARAMETER_TYPES} is supported, "
                             f"found {kinds}")
        value = typed[0].get("value")
        kind = etree.QName(typed[0]).localname
        if kind == "Real" and not math.isfinite(_as_float(archive, member, p, name, value)):
            raise ValueError(f"{_where(archive, member, p)} {name!r}: value {value!r} is not finite")
        if name in seen:
            raise ValueError(f"{_where(archive, member, p)} {name!r}: set twice in the same parameter set")
        seen.add(name)
        parameters.append(Parameter(name, kind, value))
    return tuple(parameters)


def _as_float(archive, member, element, name, value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{_where(archive, member, element)} {name!r}: {value!r} is not a number") from None


def read_system(path) -> SystemDescription:
    """Read and check an .ssp archive (module docstring).

    Parameters
    ----------
    path : str or Path
        The .ssp file.

    Returns
    -------
    SystemDescription

    Raises
    ------
    ValueError
        Missing or malformed files, schema violations and the checks of the module docstring,
        each naming the file and the offending element.
    """
    archive = Path(path)
    if not archive.is_file():
        raise ValueError(f"{archive}: no such file")
    if not zipfile.is_zipfile(archive):
        raise ValueError(f"{archive}: not an .ssp (zip) archive")
    with zipfile.ZipFile(archive) as zf:
        members = set(zf.namelist())
        root = _parse(archive, zf, SSD_NAME)
        _schema_check(archive, SSD_NAME, root, "SystemStructureDescription.xsd")
        system = root.find("ssd:System", NS)
        components = _read_components(archive, zf, members, system)
        connections = _read_connections(archive, system, components)
        start, stop, step = _read_experiment(archive, root)
        extra = _read_extra_parameter_sets(archive, zf, members, components)
    return SystemDescription(
        path=archive, name=root.get("name"), components=list(components.values()), connections=connections,
        start_time=start, stop_time=stop, step_size=step, parameter_sets=extra,
    )


def _read_components(archive, zf, members, system) -> dict:
    where = lambda element: _where(archive, SSD_NAME, element)  # noqa: E731
    for forbidden, why in (("ssd:Connectors", "system-level connectors"),
                           ("ssd:Elements/ssd:System", "nested systems"),
                           ("ssd:Elements/ssd:SignalDictionaryReference", "signal dictionaries"),
                           ("ssd:SignalDictionaries", "signal dictionaries"),
                           ("ssd:ParameterBindings", "system-level parameter bindings")):
        element = system.find(forbidden, NS)
        if element is not None:
            raise ValueError(f"{where(element)}: {why} are not supported (only FMU components joined by "
                             "component-to-component connections, with component-level parameter bindings)")
    components = {}
    for c in system.findall("ssd:Elements/ssd:Component", NS):
        name, source = c.get("name"), c.get("source")
        if name in components:
            raise ValueError(f"{where(c)} {name!r}: two components with this name")
        if c.get("type", "application/x-fmu-sharedlibrary") != "application/x-fmu-sharedlibrary":
            raise ValueError(f"{where(c)} {name!r}: type {c.get('type')!r} is not an FMU")
        if source not in members:
            raise ValueError(f"{where(c)} {name!r}: source {source!r} is not in the archive")
        sampled = any(a.get("type") == LEGACY_SAMPLED_ANNOTATION
                      for a in c.findall("ssd:Annotations/ssc:Annotation", NS))
        component = ComponentDescription(name, source, sampled=sampled)
        for k in c.findall("ssd:Connectors/ssd:Connector", NS):
            kind = k.get("kind")
            if kind not in ("input", "output"):
                raise ValueError(f"{where(k)} {name}.{k.get('name')}: kind {kind!r} is not supported (input or output)")
            types = [etree.QName(t).localname for t in k if isinstance(t.tag, str)
                     and etree.QName(t).namespace == NS["ssc"]]
            if types and types != ["Real"]:
                raise ValueError(f"{where(k)} {name}.{k.get('name')}: type {'/'.join(types)} is not supported "
                                 "(only Real connectors)")
            names = component.inputs if kind == "input" else component.outputs
            if k.get("name") in component.inputs + component.outputs:
                raise ValueError(f"{where(k)} {name}.{k.get('name')}: declared twice")
            names.append(k.get("name"))
        for b in c.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            component.bindings.append(_read_binding(archive, zf, members, name, b))
        components[name] = component
    if not components:
        raise ValueError(f"{where(system)}: the system has no components")
    for name in _sampled_components(archive, system, components):
        components[name].sampled = True
    return components


def _sampled_components(archive, system, components) -> list:
    """The components the system's :data:`SAMPLED_ANNOTATION` names."""
    names = []
    for annotation in system.findall("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") != SAMPLED_ANNOTATION:
            continue
        listing = annotation.find(f"{{{QF_NAMESPACE}}}SampledComponents")
        if listing is None:
            raise ValueError(f"{_where(archive, SSD_NAME, annotation)} {SAMPLED_ANNOTATION}: expected "
                             f"<SampledComponents> in namespace {QF_NAMESPACE}")
        for entry in listing.findall(f"{{{QF_NAMESPACE}}}Component"):
            name = entry.get("name")
            if name not in components:
                raise ValueError(f"{_where(archive, SSD_NAME, entry)} {name!r}: {SAMPLED_ANNOTATION} names no "
                                 "component of the system")
            names.append(name)
    return names


def _read_binding(archive, zf, members, component, binding) -> ParameterBinding:
    where = _where(archive, SSD_NAME, binding)
    if binding.get("prefix"):
        raise ValueError(f"{where} of {component}: prefix {binding.get('prefix')!r} is not supported "
                         "(component-level bindings name the FMU's variables directly)")
    if binding.find("ssd:ParameterMapping", NS) is not None:
        raise ValueError(f"{where} of {component}: ParameterMapping is not supported")
    source = binding.get("source")
    if source is not None:
        if binding.get("sourceBase", "SSD") != "SSD":
            raise ValueError(f"{where} of {component}: sourceBase {binding.get('sourceBase')!r} is not supported")
        if source not in members:
            raise ValueError(f"{where} of {component}: source {source!r} is not in the archive")
        return read_parameter_values(archive, zf, source)
    inline = binding.find("ssd:ParameterValues/ssv:ParameterSet", NS)
    if inline is None:
        raise ValueError(f"{where} of {component}: neither a source nor inline ParameterValues")
    return ParameterBinding(f"{SSD_NAME} (inline, line {inline.sourceline})",
                            _parameters_of(archive, SSD_NAME, inline))


def _read_connections(archive, system, components) -> list:
    connections = []
    driven = {}
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        where = _where(archive, SSD_NAME, c)
        start_e, start_c, end_e, end_c = (c.get(a) for a in ("startElement", "startConnector", "endElement", "endConnector"))
        label = f"{start_e}.{start_c} -> {end_e}.{end_c}"
        if start_e is None or end_e is None:
            raise ValueError(f"{where} {label}: connections to system-level connectors are not supported")
        for element, connector, kind in ((start_e, start_c, "outputs"), (end_e, end_c, "inputs")):
            if element not in components:
                raise ValueError(f"{where} {label}: no component named {element!r}")
            if connector not in getattr(components[element], kind):
                raise ValueError(f"{where} {label}: {element} has no {kind[:-1]} connector {connector!r}")
        if any(isinstance(child.tag, str) and etree.QName(child).localname.endswith("Transformation") for child in c):
            raise ValueError(f"{where} {label}: transformations on connections are not supported")
        if (end_e, end_c) in driven:
            raise ValueError(f"{where} {label}: {end_e}.{end_c} is already driven by {driven[(end_e, end_c)]}")
        driven[(end_e, end_c)] = f"{start_e}.{start_c}"
        connections.append(Connection(start_e, start_c, end_e, end_c))
    for component in components.values():
        for name in component.inputs:
            if (component.name, name) not in driven:
                raise ValueError(f"{archive}:{SSD_NAME}: input connector {component.name}.{name} is not connected "
                                 "(declare only connected inputs)")
    return connections


def _read_experiment(archive, root):
    experiment = root.find("ssd:DefaultExperiment", NS)
    if experiment is None:
        return 0.0, None, None
    start = float(experiment.get("startTime", 0.0))
    stop = float(experiment.get("stopTime")) if experiment.get("stopTime") is not None else None
    where = _where(archive, SSD_NAME, experiment)
    if not math.isfinite(start):
        raise ValueError(f"{where}: startTime {experiment.get('startTime')!r} is not finite")
    if stop is not None and not (math.isfinite(stop) and stop > start):
        raise ValueError(f"{where}: stopTime {experiment.get('stopTime')!r} must be finite and after the startTime "
                         f"{start!r}")
    step = None
    for annotation in experiment.findall("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") == STEP_ANNOTATION:
            master = annotation.find(f"{{{QF_NAMESPACE}}}FixedStepMaster")
            value = None if master is None else master.get("stepSize")
            try:
                step = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"{_where(archive, SSD_NAME, annotation)}: expected <FixedStepMaster stepSize=...> "
                                 f"in namespace {QF_NAMESPACE}") from None
            if not (math.isfinite(step) and step > 0):
                raise ValueError(f"{_where(archive, SSD_NAME, master)}: stepSize {value!r} must be > 0")
    return start, stop, step


def _read_extra_parameter_sets(archive, zf, members, components) -> dict:
    sets: dict = {}
    for member in sorted(members):
        if not (member.startswith("resources/") and member.endswith(".ssv")):
            continue
        stem = member[len("resources/"):-len(".ssv")]
        set_name, _, component = stem.rpartition(".")
        if not set_name or component not in components:
            continue
        sets.setdefault(set_name, {})[component] = read_parameter_values(archive, zf, member)
    return sets
