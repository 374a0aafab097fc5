"""Writing SSP 1.0 files: the SystemStructure.ssd, .ssv parameter sets, and the .ssp archive.

Only what :mod:`quav_ftc.cosim.system` accepts is written: one flat system of FMU components,
component-to-component connections, component-level parameter bindings by ``source``, and a
DefaultExperiment whose annotation carries the fixed communication step.

Annotations: every engine the project runs (our master, FMPy, ecos, libcosim, OMSimulator) must
load the SSD unmodified, so annotations stand only where the SSP 1.0 schema allows them *and*
every one of those engines accepts them. OMSimulator 3.0 refuses any child of a Component other
than Connectors, ElementGeometry and ParameterBindings, and imports a system only when the first
``ssc:Annotation`` of the system is its own ``org.openmodelica`` annotation with an
``oms:SimulationInformation`` (which says fixed-step master and step). The system's Annotations
therefore hold that annotation first, then ours, :data:`~quav_ftc.cosim.system.SAMPLED_ANNOTATION`,
naming the sampled components. The step annotation stays in the DefaultExperiment (OMSimulator
reads an annotation there only when it is its own, and ignores ours).
"""

from __future__ import annotations

import zipfile
from decimal import Decimal
from pathlib import Path
from xml.sax.saxutils import quoteattr

from quav_ftc.cosim.system import (
    OMS_ANNOTATION,
    OMS_NAMESPACE,
    QF_NAMESPACE,
    SAMPLED_ANNOTATION,
    SSD_NAME,
    STEP_ANNOTATION,
)
from quav_ftc.cosim.values import typed_text

_SSD_NS = ('xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
           'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"')
_SSV_NS = ('xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
           'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')


def ssd_text(name: str, components: list, connections: list, *, stop_time: float, step_size: float,
             description: str = "") -> str:
    """The SystemStructure.ssd of one flat system.

    Parameters
    ----------
    name : str
        System name.
    components : list of :class:`~quav_ftc.cosim.system.ComponentDescription`
    connections : list of (start_element, start_connector, end_element, end_connector)
    stop_time, step_size : float
        DefaultExperiment stop time and the communication step of its annotation.
    description : str
    """
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription {_SSD_NS} version="1.0" name={quoteattr(name)}>',
             f'  <ssd:System name={quoteattr(name)} description={quoteattr(description)}>',
             '    <ssd:Elements>']
    for c in components:
        lines.append(f'      <ssd:Component name={quoteattr(c.name)} type="application/x-fmu-sharedlibrary" '
                     f'source={quoteattr(c.source)}>')
        lines.append('        <ssd:Connectors>')
        for kind, names in (("input", c.inputs), ("output", c.outputs)):
            for connector in names:
                lines.append(f'          <ssd:Connector name={quoteattr(connector)} kind="{kind}"><ssc:Real/></ssd:Connector>')
        lines.append('        </ssd:Connectors>')
        if c.bindings:
            lines.append('        <ssd:ParameterBindings>')
            for source in c.bindings:
                lines.append(f'          <ssd:ParameterBinding source={quoteattr(source)}/>')
            lines.append('        </ssd:ParameterBindings>')
        lines.append('      </ssd:Component>')
    lines += ['    </ssd:Elements>', '    <ssd:Connections>']
    for start_e, start_c, end_e, end_c in connections:
        lines.append(f'      <ssd:Connection startElement={quoteattr(start_e)} startConnector={quoteattr(start_c)} '
                     f'endElement={quoteattr(end_e)} endConnector={quoteattr(end_c)}/>')
    lines += ['    </ssd:Connections>', *_system_annotations(components, step_size), '  </ssd:System>',
              f'  <ssd:DefaultExperiment startTime="0.0" stopTime="{stop_time!r}">',
              '    <ssd:Annotations>',
              f'      <ssc:Annotation type="{STEP_ANNOTATION}">'
              f'<qf:FixedStepMaster xmlns:qf="{QF_NAMESPACE}" stepSize="{step_size!r}"/></ssc:Annotation>',
              '    </ssd:Annotations>',
              '  </ssd:DefaultExperiment>',
              '</ssd:SystemStructureDescription>', '']
    return "\n".join(lines)


def _decimal(value: float) -> str:
    """``value`` in positional notation (``0.00001``, not ``1e-05``): OMSimulator's schema types it xs:decimal."""
    return format(Decimal(repr(float(value))), "f")


def _system_annotations(components: list, step_size: float) -> list:
    """The system's Annotations: OMSimulator's first (it reads only the first), then the sampled components."""
    lines = ['    <ssd:Annotations>',
             f'      <ssc:Annotation type="{OMS_ANNOTATION}">',
             f'        <oms:Annotations xmlns:oms="{OMS_NAMESPACE}">',
             '          <oms:SimulationInformation>',
             f'            <oms:FixedStepMaster description="oms-ma" stepSize="{_decimal(step_size)}" '
             'relativeTolerance="0.0001"/>',
             '          </oms:SimulationInformation>',
             '        </oms:Annotations>',
             '      </ssc:Annotation>']
    sampled = [c.name for c in components if c.sampled]
    if sampled:
        lines += [f'      <ssc:Annotation type="{SAMPLED_ANNOTATION}">',
                  f'        <qf:SampledComponents xmlns:qf="{QF_NAMESPACE}">',
                  *(f'          <qf:Component name={quoteattr(name)}/>' for name in sampled),
                  '        </qf:SampledComponents>',
                  '      </ssc:Annotation>']
    return lines + ['    </ssd:Annotations>']


def ssv_text(name: str, parameters: dict, description: str = "") -> str:
    """An .ssv parameter set: ``{variable: value}`` with the type from the Python value."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssv:ParameterSet {_SSV_NS} version="1.0" name={quoteattr(name)}'
             + (f' description={quoteattr(description)}' if description else '') + '>',
             '  <ssv:Parameters>']
    for variable, value in parameters.items():
        kind, text = typed_text(value)
        lines.append(f'    <ssv:Parameter name={quoteattr(variable)}><ssv:{kind} value={quoteattr(text)}/></ssv:Parameter>')
    lines += ['  </ssv:Parameters>', '</ssv:ParameterSet>', '']
    return "\n".join(lines)


def pack_ssp(path, ssd: str, resources: dict) -> Path:
    """Write an .ssp: ``SystemStructure.ssd`` plus ``{archive name: file path or bytes}``.

    Entries are stored in sorted order with a fixed timestamp so that the same input gives the
    same archive bytes.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for member, content in [(SSD_NAME, ssd.encode()), *sorted(resources.items())]:
            data = Path(content).read_bytes() if isinstance(content, (str, Path)) else content
            info = zipfile.ZipInfo(member, date_time=(2020, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, data)
    return path
