"""The modelDescription.xml of a slave class: FMI 2.0 (:func:`model_description`) and FMI 3.0
(:func:`model_description3`) co-simulation, and Model Exchange beside it for a slave with continuous states
(``state_derivatives``: a ``derivative`` attribute on each derivative, ModelStructure's Derivatives /
ContinuousStateDerivative in the order of the state vector).

Both are written from the same declarations: the FMI 2.0 Real, Integer, Enumeration, Boolean and String
variables become FMI 3.0 Float64, Int32, Enumeration, Boolean and String ones with the same value references;
FMI 3.0 adds the slave's :class:`~pyfmu_build.clocks.Clock` (value references after every variable and
the independent ``time``) and addresses ModelStructure entries by value reference where FMI 2.0 counts
ScalarVariable indices.
"""

from __future__ import annotations

import inspect
from xml.sax.saxutils import quoteattr

from .clocks import clock_references, time_reference
from .slave import is_initial_unknown
from .variables import Enumeration, Real
from .wrapper_files import WRAPPER_SOURCES

LOG_CATEGORIES = (
    ("logInfo", "Messages the slave logs at level info (only with debug logging on)"),
    ("logStatusWarning", "Warnings"),
    ("logStatusDiscard", "Refused steps"),
    ("logStatusError", "Errors, with the Python traceback"),
    ("logStatusFatal", "Fatal errors, with the Python traceback"),
)


def _attributes(**values) -> str:
    return "".join(f" {key}={quoteattr(str(value))}" for key, value in values.items() if value is not None)


def _number(value: float) -> str:
    return repr(float(value))


def _start_text(variable) -> str | None:
    if variable.start is None:
        return None
    if isinstance(variable, Real):
        return _number(variable.start)
    if variable.type_name == "Boolean":
        return "true" if variable.start else "false"
    if isinstance(variable, Enumeration):
        return str(variable.value_of(variable.start))
    return str(variable.start)


def _initial_dependencies(slave_class, variables, position_of) -> dict:
    """``{attribute: (indices, kinds)}`` of the InitialUnknowns that declare their dependencies.

    FMI 2.0's Knowns in initialisation mode are the inputs and the variables with initial="exact"
    (and the time): an unknown's list is its declared inputs plus every exact variable, since
    ``setup`` may read any parameter; each enters as "dependent" (no particular structure).
    """
    knowns = [position_of[variable.attribute] for variable, _ in variables if variable.initial == "exact"]
    result = {}
    for attribute, inputs in slave_class._pyfmu_initial_dependencies.items():
        indices = sorted({*knowns, *(position_of[name] for name in inputs)} - {position_of[attribute]})
        result[attribute] = (" ".join(map(str, indices)), " ".join(["dependent"] * len(indices)))
    return result


def _header(slave_class, version: str, **identity) -> list:
    description = slave_class.description or (inspect.getdoc(slave_class) or "").split("\n")[0]
    return ['<?xml version="1.0" encoding="UTF-8"?>',
            "<fmiModelDescription" + _attributes(
                fmiVersion=version, modelName=slave_class.__name__, **identity,
                description=description or None, generationTool="pyfmu_build",
                variableNamingConvention="flat", **({"numberOfEventIndicators": 0} if version == "2.0" else {})) + ">"]


def _units(variables, extra=()) -> list:
    units = sorted({*extra, *(v.unit for v, _ in variables if getattr(v, "unit", None))})
    if not units:
        return []
    return ["  <UnitDefinitions>", *(f"    <Unit{_attributes(name=unit)}/>" for unit in units), "  </UnitDefinitions>"]


def _type_definitions(slave_class, fmi3: bool) -> list:
    """One type per Enumeration type: FMI 2.0's SimpleType/Enumeration, FMI 3.0's EnumerationType."""
    if not slave_class._pyfmu_enumeration_types:
        return []
    lines = ["  <TypeDefinitions>"]
    for type_name, items in slave_class._pyfmu_enumeration_types.items():
        indent = "      " if fmi3 else "        "
        lines += ([f"    <EnumerationType{_attributes(name=type_name)}>"] if fmi3 else
                  [f"    <SimpleType{_attributes(name=type_name)}>", "      <Enumeration>"])
        lines += [f"{indent}<Item{_attributes(name=item, value=value)}/>" for value, item in enumerate(items, start=1)]
        lines += ["    </EnumerationType>"] if fmi3 else ["      </Enumeration>", "    </SimpleType>"]
    lines.append("  </TypeDefinitions>")
    return lines


def _categories_and_experiment(slave_class) -> list:
    lines = ["  <LogCategories>",
             *(f"    <Category{_attributes(name=name, description=text)}/>" for name, text in LOG_CATEGORIES),
             "  </LogCategories>"]
    experiment = slave_class.default_experiment
    if experiment:
        lines.append("  <DefaultExperiment" + _attributes(
            startTime=_number(experiment["start_time"]) if "start_time" in experiment else None,
            stopTime=_number(experiment["stop_time"]) if "stop_time" in experiment else None,
            tolerance=_number(experiment["tolerance"]) if "tolerance" in experiment else None,
            stepSize=_number(experiment["step_size"]) if "step_size" in experiment else None) + "/>")
    return lines


def _structure(slave_class, variables, position_of, extra_dependencies=None):
    """``(outputs, initial_unknowns)``: per entry ``(position, dependencies, kinds)`` in ``position_of``'s numbering.

    ``extra_dependencies`` (FMI 3.0 clocks) maps a clocked output's attribute to the list that replaces its declared
    one; FMI 3.0 lists no clocked variable among the InitialUnknowns.
    """
    outputs, initial_unknowns = [], []
    dependencies = slave_class._pyfmu_output_dependencies
    initial_dependencies = _initial_dependencies(slave_class, variables, position_of)
    states = [state for state, _ in slave_class._pyfmu_states]
    continuous = {*states, *(derivative for _, derivative in slave_class._pyfmu_states)}
    for variable, _ in variables:
        position = position_of[variable.attribute]
        if variable.causality == "output":
            declared = (extra_dependencies or {}).get(variable.attribute)
            if declared is None:
                names = dependencies.get(variable.attribute)
                # Model Exchange's Knowns are the states too: an output computed by derivatives() may depend on
                # any of them (an output that is a state is that Known itself, and keeps its declaration)
                if names is not None and variable.attribute not in continuous:
                    names = (*names, *states)
                declared = None if names is None else " ".join(
                    str(index) for index in sorted(position_of[name] for name in names))
            outputs.append((position, declared, None))
        # FMI 2.0 and 3.0 list the states and derivatives that initialisation computes among the initial unknowns
        clocked = variable.attribute in (extra_dependencies or {})
        if not clocked and (is_initial_unknown(variable)
                            or (variable.attribute in continuous and variable.initial != "exact")):
            # without a declaration no dependencies: FMI reads that as "depends on every Known"
            initial_unknowns.append((position, *initial_dependencies.get(variable.attribute, (None, None))))
    return outputs, initial_unknowns


def model_description(slave_class: type, guid: str, model_identifier: str, standalone: bool = False) -> str:
    """The FMI 2.0 modelDescription.xml text of ``slave_class``.

    ``needsExecutionTool`` is true unless the FMU is ``standalone``: a linked FMU needs the Python
    installation it was built with on the machine that runs it.
    """
    variables = slave_class.variables()
    lines = _header(slave_class, "2.0", guid=guid)
    capable = "true" if slave_class.can_get_and_set_state else "false"
    sources = ["    <SourceFiles>", *(f"      <File{_attributes(name=path.name)}/>" for path in WRAPPER_SOURCES),
               "    </SourceFiles>"]
    if slave_class._pyfmu_states:
        # one binary serves both interfaces: the same modelIdentifier
        lines.append("  <ModelExchange" + _attributes(
            modelIdentifier=model_identifier, needsExecutionTool="false" if standalone else "true",
            completedIntegratorStepNotNeeded="true", canBeInstantiatedOnlyOncePerProcess="false",
            canNotUseMemoryManagementFunctions="true", canGetAndSetFMUstate=capable, canSerializeFMUstate=capable,
            providesDirectionalDerivative="false") + ">")
        lines += [*sources, "  </ModelExchange>"]
    lines.append("  <CoSimulation" + _attributes(
        modelIdentifier=model_identifier, needsExecutionTool="false" if standalone else "true",
        canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false",
        maxOutputDerivativeOrder=0, canRunAsynchronuously="false",
        canBeInstantiatedOnlyOncePerProcess="false", canNotUseMemoryManagementFunctions="true",
        canGetAndSetFMUstate=capable, canSerializeFMUstate=capable,
        providesDirectionalDerivative="false") + ">")
    lines += [*sources, "  </CoSimulation>"]
    lines += _units(variables) + _type_definitions(slave_class, fmi3=False) + _categories_and_experiment(slave_class)
    # ScalarVariable indices count from 1 in value-reference order
    position_of = {variable.attribute: position for position, (variable, _) in enumerate(variables, start=1)}
    state_of = {derivative: state for state, derivative in slave_class._pyfmu_states}
    lines.append("  <ModelVariables>")
    for variable, value_reference in variables:
        lines.append("    <ScalarVariable" + _attributes(
            name=variable.name, valueReference=value_reference,
            description=variable.description or None, causality=variable.causality,
            variability=variable.variability, initial=variable.initial) + ">")
        lines.append(f"      <{variable.type_name}" + _attributes(
            declaredType=getattr(variable, "declared_type", None), start=_start_text(variable),
            unit=getattr(variable, "unit", None),
            derivative=position_of[state_of[variable.attribute]] if variable.attribute in state_of else None) + "/>")
        lines.append("    </ScalarVariable>")
    lines.append("  </ModelVariables>")
    outputs, initial_unknowns = _structure(slave_class, variables, position_of)
    # the order of the derivatives is the order of the continuous-state vector (state_derivatives' order); each
    # may depend on every Known (no dependencies attribute)
    derivatives = [(position_of[derivative], None, None) for _, derivative in slave_class._pyfmu_states]
    lines.append("  <ModelStructure>")
    for tag, indices in (("Outputs", outputs), ("Derivatives", derivatives), ("InitialUnknowns", initial_unknowns)):
        if indices:
            lines.append(f"    <{tag}>")
            lines += [f"      <Unknown{_attributes(index=index, dependencies=depends, dependenciesKind=kinds)}/>"
                      for index, depends, kinds in indices]
            lines.append(f"    </{tag}>")
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


#: The FMI 3.0 element of each declaration's type_name.
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Enumeration", "Boolean": "Boolean",
              "String": "String"}


def model_description3(slave_class: type, token: str, model_identifier: str, standalone: bool = False,
                       clock_mode: str = "clock") -> str:
    """The FMI 3.0 co-simulation (and, for a slave with continuous states, Model Exchange) modelDescription.xml text
    of ``slave_class`` (instantiation token ``token``).

    ``hasEventMode`` is true (the host may use event mode; a slave with a clock needs it). A clocked output is
    written ``variability="discrete"`` with ``clocks`` its clock's value reference, and its ModelStructure
    dependencies are its clock and every input: the tick runs ``step``, which reads the inputs set in event mode.
    ``clock_mode="step"`` leaves the clock out (:mod:`pyfmu_build.clocks`): no ``<Clock>``, every variable as
    declared; the time keeps its value reference.
    """
    variables = slave_class.variables()
    clocks = slave_class._pyfmu_clocks if clock_mode == "clock" else ()
    clock_vr = clock_references(slave_class)
    clocked_by = {attribute: clock_vr[clock.attribute] for clock in clocks for attribute in clock.clocks}
    capable = "true" if slave_class.can_get_and_set_state else "false"
    lines = _header(slave_class, "3.0", instantiationToken=token)
    if slave_class._pyfmu_states:
        # one binary serves both interfaces: the same modelIdentifier
        lines.append("  <ModelExchange" + _attributes(
            modelIdentifier=model_identifier, needsExecutionTool="false" if standalone else "true",
            canBeInstantiatedOnlyOncePerProcess="false", canGetAndSetFMUState=capable, canSerializeFMUState=capable,
            providesDirectionalDerivatives="false", providesAdjointDerivatives="false",
            providesPerElementDependencies="false", needsCompletedIntegratorStep="false",
            providesEvaluateDiscreteStates="false") + "/>")
    lines.append("  <CoSimulation" + _attributes(
        modelIdentifier=model_identifier, needsExecutionTool="false" if standalone else "true",
        canBeInstantiatedOnlyOncePerProcess="false", canGetAndSetFMUState=capable, canSerializeFMUState=capable,
        providesDirectionalDerivatives="false", providesAdjointDerivatives="false",
        providesPerElementDependencies="false", canHandleVariableCommunicationStepSize="true",
        maxOutputDerivativeOrder=0, providesIntermediateUpdate="false", mightReturnEarlyFromDoStep="false",
        canReturnEarlyAfterIntermediateUpdate="false", hasEventMode="true",
        providesEvaluateDiscreteStates="false") + "/>")
    lines += _units(variables, ("s",)) + _type_definitions(slave_class, fmi3=True)
    lines += _categories_and_experiment(slave_class)
    lines.append("  <ModelVariables>")
    lines.append("    <Float64" + _attributes(name="time", valueReference=time_reference(slave_class),
                                             description="Simulation time", causality="independent",
                                             variability="continuous", unit="s") + "/>")
    vr_of = {variable.attribute: value_reference for variable, value_reference in variables}
    state_of = {derivative: state for state, derivative in slave_class._pyfmu_states}
    for variable, value_reference in variables:
        clock = clocked_by.get(variable.attribute)
        element = FMI3_TYPES[variable.type_name]
        attributes = _attributes(
            name=variable.name, valueReference=value_reference, description=variable.description or None,
            causality=variable.causality, variability="discrete" if clock is not None else variable.variability,
            clocks=clock, declaredType=getattr(variable, "declared_type", None), initial=variable.initial,
            start=None if element == "String" else _start_text(variable), unit=getattr(variable, "unit", None),
            derivative=vr_of[state_of[variable.attribute]] if variable.attribute in state_of else None)
        if element == "String" and variable.start is not None:
            lines += [f"    <String{attributes}>", f"      <Start{_attributes(value=variable.start)}/>",
                      "    </String>"]
        else:
            lines.append(f"    <{element}{attributes}/>")
    for clock in clocks:
        constant = clock.interval_variability == "constant"
        lines.append("    <Clock" + _attributes(
            name=clock.name, valueReference=clock_vr[clock.attribute], description=clock.description or None,
            causality=clock.causality, intervalVariability=clock.interval_variability,
            intervalDecimal=_number(clock.interval) if constant else None) + "/>")
    lines.append("  </ModelVariables>")
    inputs = [str(value_reference) for variable, value_reference in variables if variable.causality == "input"]
    clocked = {attribute: " ".join([str(vr), *inputs]) for attribute, vr in clocked_by.items()}
    outputs, initial_unknowns = _structure(slave_class, variables, vr_of, clocked)
    # in the order of the continuous-state vector, each depending on every Known (no dependencies attribute)
    derivatives = [(vr_of[derivative], None, None) for _, derivative in slave_class._pyfmu_states]
    lines.append("  <ModelStructure>")
    for tag, entries in (("Output", outputs), ("ContinuousStateDerivative", derivatives),
                         ("InitialUnknown", initial_unknowns)):
        lines += [f"    <{tag}{_attributes(valueReference=vr, dependencies=depends, dependenciesKind=kinds)}/>"
                  for vr, depends, kinds in entries]
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"
