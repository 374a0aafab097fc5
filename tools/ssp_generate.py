"""Generate the committed system description ssp/ from the core: the SSD and every parameter set.

    python3 tools/ssp_generate.py [SSP_DIR]     # default: the repository's ssp/

The product never writes into the repository: ``quav-ftc build`` packs the installed copy of
ssp/ (quav_ftc.system.quadrotor.system_files). This script regenerates those files when the core
presets, the paper scenarios or the FMU interface change; tests/cosim/test_ssp_files.py fails while
the committed files differ from what it generates.

The quadrotor SSP system: wiring, parameter sets generated from the core, results as SimulationResult.

System (``ssp/SystemStructure.ssd``): components ``Scenario`` (Scenario.fmu), ``Controller``
(FaultTolerantController.fmu, annotated as sampled) and ``Plant`` (QuadrotorPlant.fmu); every
connection but one kind joins two variables of the same name (docs/fmus.md): Scenario references ->
Controller, Scenario rho/F and rotor faults (eta_rotor*, stuck_rotor*) -> Plant, Controller controls
-> Plant, and Plant ``measured_<state>`` (the states after the sensor block) -> Controller ``<state>``.

Parameter sets (``ssp/parameters/<set>.<Component>.ssv``, generated from the core presets and
the paper scenarios by :func:`parameter_set_files`; groups replace each other because every set
of a group sets the same parameters):

========================  ==========================  ==============================================
group                     sets                        components
========================  ==========================  ==============================================
preset                    ``table1``, ``rigid_body``, Plant (Table 1 values, coupling, rotors, x0,
                          ``rotors``                  RK4 steps) and Controller (every gain of the
                                                      core preset)
controller                ``adrc``, ``cc1``, ``cc2``  Controller
fault case                ``none``, ``constant``,     Scenario (the whole paper scenario of section 4)
                          ``time_varying``
========================  ==========================  ==============================================

The SSD binds one set per component, ``default`` (``default.<Component>.ssv``): the merge of
``table1``, ``cc2`` and ``constant`` (:data:`DEFAULT_SETS`). One binding per component is what
ecos needs: it applies a binding only when asked for its ParameterSet ``name``
(``ecos simulate --parameterSet default``), and the parts of one set share that name.

Variants (``ssp/variants/<set>.ssd``, packed as ``<set>.ssd`` in the archive's root, SSP 1.0's
variants of one system): one per shipped set other than ``default``, the system of
SystemStructure.ssd with the SSD named ``<set>`` and, for each component the set covers, one
inline binding of ``default`` merged with the set (the set's values win); the other components
bind ``resources/default.<Component>.ssv`` as the SSD does. An engine that applies only an SSD's
own bindings runs the set from its variant (OMSimulator: ``oms_activateVariant(model, "<set>")``),
as our master runs ``--parameter-set <set>``. One inline binding, not ``default`` then the set:
OMSimulator 3.0 applies the first of two bindings of a component and not the second.
"""

from __future__ import annotations

import sys
from pathlib import Path

from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.vocabulary import ATTITUDE_REFERENCE_NAMES, CONTROL_NAMES, CONTROLLERS, FAULT_CASES, STATE_NAMES
from quav_ftc.cosim.ssp_files import ssd_text, ssv_text
from quav_ftc.cosim.system import ComponentDescription
from quav_ftc.fmus.interface import (
    DISTURBANCE_NAMES,
    EFFECTIVENESS_NAMES,
    ESO_NAMES,
    MEASURED_NAMES,
    MOTOR_NAMES,
    REFERENCE_NAMES,
    ROTOR_INPUT_NAMES,
)
from quav_ftc.fmus.parameters import (
    SELECTORS,
    controller_parameter_values,
    plant_parameter_values,
    scenario_parameter_values,
)
from quav_ftc.system.quadrotor import COMPONENT_FMUS

SYSTEM_NAME = "QuadrotorFTC"
#: Parameter-set groups: group -> (sets, components).
GROUPS = {
    "preset": (("table1", "rigid_body", "rotors"), ("Plant", "Controller")),
    "controller": (CONTROLLERS, ("Controller",)),
    "fault case": (FAULT_CASES, ("Scenario",)),
}
#: The sets merged into the ``default`` set the SSD binds (one per group).
DEFAULT_SETS = ("table1", "cc2", "constant")
DEFAULT_SET = "default"
#: Core preset behind each preset set.
PRESET_OF_SET = {"table1": "paper", "rigid_body": "rigid_body", "rotors": "rotors"}
STOP_TIME = 50.0
STEP_SIZE = 1e-3
CONTROLLER_OUTPUTS = CONTROL_NAMES + ATTITUDE_REFERENCE_NAMES + ESO_NAMES


def fmu_source(component: str) -> str:
    """Archive path of a component's FMU."""
    return f"resources/{COMPONENT_FMUS[component]}.fmu"


def set_file(set_name: str, component: str) -> str:
    """File name of one component's part of a parameter set."""
    return f"{set_name}.{component}.ssv"


def system_components() -> list:
    """The three components with their connectors and default bindings."""
    bindings = {c: [f"resources/{set_file(DEFAULT_SET, c)}"] for c in COMPONENT_FMUS}
    return [
        ComponentDescription("Scenario", fmu_source("Scenario"), [],
                             list(REFERENCE_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES + ROTOR_INPUT_NAMES),
                             bindings["Scenario"]),
        ComponentDescription("Controller", fmu_source("Controller"), list(STATE_NAMES + REFERENCE_NAMES), list(CONTROLLER_OUTPUTS),
                      bindings["Controller"], sampled=True),
        ComponentDescription("Plant", fmu_source("Plant"),
                             list(CONTROL_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES + ROTOR_INPUT_NAMES),
                             list(STATE_NAMES + MEASURED_NAMES + MOTOR_NAMES), bindings["Plant"]),
    ]


def system_connections() -> list:
    """Every connection of the loop, as (start element, start connector, end element, end connector)."""
    return ([("Scenario", n, "Controller", n) for n in REFERENCE_NAMES]
            + [("Scenario", n, "Plant", n) for n in EFFECTIVENESS_NAMES + DISTURBANCE_NAMES + ROTOR_INPUT_NAMES]
            + [("Controller", n, "Plant", n) for n in CONTROL_NAMES]
            + [("Plant", m, "Controller", n) for m, n in zip(MEASURED_NAMES, STATE_NAMES)])


def system_ssd() -> str:
    """The text of ssp/SystemStructure.ssd."""
    return ssd_text(SYSTEM_NAME, system_components(), system_connections(), stop_time=STOP_TIME, step_size=STEP_SIZE,
                    description="Liu et al. 2022 QUAV: Scenario -> FaultTolerantController -> QuadrotorPlant -> "
                                "FaultTolerantController (quav-ftc)")


# --------------------------------------------------------------------------------------------
# Parameter sets from the core


def parameter_sets() -> dict:
    """``{set: {component: {parameter: value}}}`` of every set (module docstring)."""
    sets: dict = {}
    for set_name, preset_name in PRESET_OF_SET.items():
        preset = get_preset(preset_name)
        sets[set_name] = {"Plant": plant_parameter_values(preset, paper_scenario("none").initial_state),
                           "Controller": controller_parameter_values(preset)}
    for controller in GROUPS["controller"][0]:
        sets[controller] = {"Controller": {"controller": SELECTORS["controller"].value(controller)}}
    for case in FAULT_CASES:
        # every fault-case set gives every fault parameter (the constant case's steps and the time-varying
        # case's sines), so that a later set replaces an earlier one completely
        sets[case] = {"Scenario": scenario_parameter_values(paper_scenario(case))}
    default: dict = {}
    for name in DEFAULT_SETS:
        for component, values in sets[name].items():
            default.setdefault(component, {}).update(values)
    sets[DEFAULT_SET] = default
    return sets


def variant_names() -> tuple:
    """The sets that get a variant SSD: every shipped set but ``default`` (SystemStructure.ssd binds it)."""
    return tuple(name for names, _ in GROUPS.values() for name in names)


def _inline_binding(set_name: str, values: dict) -> str:
    """A component's ParameterBinding holding the set inline (SSP 1.0 ssd:ParameterValues)."""
    ssv = ssv_text(set_name, values).split("\n", 1)[1].rstrip("\n")  # without the XML declaration
    return "\n".join(["<ssd:ParameterBinding>", "          <ssd:ParameterValues>",
                      *(f"            {line}" for line in ssv.splitlines()),
                      "          </ssd:ParameterValues>", "        </ssd:ParameterBinding>"])


def variant_ssd(set_name: str) -> str:
    """The text of ssp/variants/<set>.ssd: SystemStructure.ssd running ``default`` merged with the set."""
    sets = parameter_sets()
    text = system_ssd()
    root = f'version="1.0" name="{SYSTEM_NAME}">'
    assert text.count(root) == 1
    text = text.replace(root, f'version="1.0" name="{set_name}">')
    for component, values in sets[set_name].items():
        binding = f'<ssd:ParameterBinding source="resources/{set_file(DEFAULT_SET, component)}"/>'
        assert text.count(binding) == 1, binding
        text = text.replace(binding, _inline_binding(set_name, {**sets[DEFAULT_SET][component], **values}))
    return text


def parameter_set_files() -> dict:
    """``{file name: text}`` of ssp/parameters/."""
    files = {}
    for set_name, per_component in parameter_sets().items():
        for component, values in per_component.items():
            files[set_file(set_name, component)] = ssv_text(set_name, values)
    return files


def generated_files() -> dict:
    """``{path relative to ssp/: text}`` of every generated file under ssp/."""
    return {"SystemStructure.ssd": system_ssd(), **{f"parameters/{k}": v for k, v in parameter_set_files().items()},
            **{f"variants/{name}.ssd": variant_ssd(name) for name in variant_names()}}


def write_generated(ssp_dir) -> list:
    """Write :func:`generated_files` into ``ssp_dir`` (the repository's ssp/); returns the paths."""
    written = []
    for relative, text in generated_files().items():
        path = Path(ssp_dir) / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        written.append(path)
    return written




def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    target = Path(argv[0]) if argv else Path(__file__).resolve().parents[1] / "ssp"
    for written in write_generated(target):
        print(written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
