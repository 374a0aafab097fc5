"""The variable names, units and descriptions shared by the three quadrotor FMUs.

The names are the FMUs' public interface (docs/fmus.md lists them; the SSP system wires them):
every connection of the loop joins two variables of the same name,

- Scenario ``X_ref``, ``X_ref_dot``, ``X_ref_ddot``, ... ``psi_ref_ddot`` -> FaultTolerantController,
- Scenario ``rho_X`` .. ``rho_psi`` and ``F_X`` .. ``F_psi`` -> QuadrotorPlant,
- FaultTolerantController ``U1``, ``U_X`` .. ``U_psi`` -> QuadrotorPlant,
- Scenario ``eta_rotor1`` .. ``eta_rotor4`` and ``stuck_rotor1`` .. ``stuck_rotor4`` (the per-rotor faults of the
  ``rotors`` coupling) -> QuadrotorPlant,
- QuadrotorPlant ``measured_X`` .. ``measured_psi_dot`` (the 12 states as the sensors measure them) ->
  FaultTolerantController ``X`` .. ``psi_dot``: the one connection between differently named variables (the
  Plant's ``X`` .. ``psi_dot`` stay the true states).

Names, units and descriptions only (no FMI library): the slaves in ``fmu_src/`` declare each group
of Real variables as one ``pyfmu_build.RealBlock`` with the units and descriptions given here.
"""

from __future__ import annotations

from quav_ftc.core.rotors import ROTOR_INPUT_NAMES, ROTOR_NAMES
from quav_ftc.core.vocabulary import ATTITUDE_REFERENCE_NAMES, CHANNELS, CONTROL_NAMES, REFERENCE_CHANNELS, STATE_NAMES

_REFERENCE_ORDERS = (("", "value"), ("_dot", "first derivative"), ("_ddot", "second derivative"))
#: Reference inputs/outputs in the order of the core's (4, 3) reference rows, flattened row by row.
REFERENCE_NAMES = tuple(f"{c}_ref{suffix}" for c in REFERENCE_CHANNELS for suffix, _ in _REFERENCE_ORDERS)
EFFECTIVENESS_NAMES = tuple(f"rho_{c}" for c in CHANNELS)
DISTURBANCE_NAMES = tuple(f"F_{c}" for c in CHANNELS)
#: ESO estimates in the core's order: Z1, Z2, Z3 of X, then of Y, ... (``ControllerOutput.eso`` flattened).
ESO_NAMES = tuple(f"Z{k}_{c}" for c in CHANNELS for k in (1, 2, 3))
#: The input each channel's ESO was fed at the sample (``B0 * eso_input`` is its modelled input effect).
ESO_INPUT_NAMES = tuple(f"eso_input_{c}" for c in CHANNELS)
#: The Plant's measured states (what the controller reads), in state order: ``measured_X`` ...
MEASURED_NAMES = tuple(f"measured_{name}" for name in STATE_NAMES)
#: The Plant's motor states of the rotors coupling (each rotor's lagged thrust before its faults): ``motor_rotor1`` ...
MOTOR_NAMES = tuple(f"motor_{name}" for name in ROTOR_NAMES)

_POSITION = {"X", "Y", "Z"}


def channel_unit(channel: str, order: int) -> str:
    """SI unit of the ``order``-th time derivative (0, 1, 2) of a channel's coordinate."""
    base = "m" if channel in _POSITION else "rad"
    return (base, f"{base}/s", f"{base}/s2")[order]


def state_unit(name: str) -> str:
    """Unit of a state name of ``result.STATE_NAMES``."""
    channel = name[:-4] if name.endswith("_dot") else name
    return channel_unit(channel, 1 if name.endswith("_dot") else 0)


def state_description(name: str) -> str:
    channel = name[:-4] if name.endswith("_dot") else name
    what = {"X": "position X", "Y": "position Y", "Z": "altitude Z", "theta": "pitch angle theta",
            "phi": "roll angle phi", "psi": "yaw angle psi"}[channel]
    return f"rate of the {what}" if name.endswith("_dot") else what


def control_unit(name: str) -> str:
    """U1 is a thrust [N]; the other inputs act as accelerations of their channel."""
    return "N" if name == "U1" else channel_unit(name[2:], 2)


CONTROL_DESCRIPTIONS = {
    "U1": "total thrust (drives X, Y, Z through the attitude in the rigid_body coupling)",
    "U_X": "position virtual control of X (drives X directly in the paper coupling)",
    "U_Y": "position virtual control of Y (drives Y directly in the paper coupling)",
    "U_Z": "position virtual control of Z (drives Z directly in the paper coupling)",
    "U_theta": "pitch control input",
    "U_phi": "roll control input",
    "U_psi": "yaw control input",
}


def reference_unit(name: str) -> str:
    channel, _, suffix = name.partition("_ref")
    return channel_unit(channel, {"": 0, "_dot": 1, "_ddot": 2}[suffix])


def reference_description(name: str) -> str:
    channel, _, suffix = name.partition("_ref")
    order = dict(_REFERENCE_ORDERS)[suffix]
    return f"reference of {channel} (eq. 38), {order}"


def eso_unit(name: str) -> str:
    order, channel = int(name[1]) - 1, name[3:]
    return channel_unit(channel, order)


def eso_description(name: str) -> str:
    order, channel = int(name[1]), name[3:]
    what = {1: "output", 2: "rate", 3: "total disturbance"}[order]
    return f"ESO estimate Z{order} of channel {channel} ({what}) used by the law"


def unit_of(name: str) -> str:
    """SI unit of any interface variable (state, control, reference, rho, F, ESO estimate, theta_d/phi_d)."""
    if name in STATE_NAMES:
        return state_unit(name)
    if name in CONTROL_NAMES:
        return control_unit(name)
    if name in REFERENCE_NAMES:
        return reference_unit(name)
    if name in EFFECTIVENESS_NAMES:
        return "1"
    if name in DISTURBANCE_NAMES:
        return channel_unit(name[2:], 2)
    if name in ESO_NAMES:
        return eso_unit(name)
    if name in ATTITUDE_REFERENCE_NAMES:
        return "rad"
    if name in ESO_INPUT_NAMES:
        return channel_unit(name[10:], 2)
    if name in ROTOR_INPUT_NAMES:
        return "1" if name.startswith("eta_") else "N"
    if name in MEASURED_NAMES:
        return state_unit(name[9:])
    if name in MOTOR_NAMES:
        return "N"
    raise KeyError(f"{name!r} is not an interface variable of the quadrotor FMUs")


def description_of(name: str) -> str:
    """Description of any interface variable (see :func:`unit_of`)."""
    if name in STATE_NAMES:
        return state_description(name)
    if name in CONTROL_NAMES:
        return CONTROL_DESCRIPTIONS[name]
    if name in REFERENCE_NAMES:
        return reference_description(name)
    if name in EFFECTIVENESS_NAMES:
        return f"actuator effectiveness of channel {name[4:]} (eq. 39-42), in [0, 1]"
    if name in DISTURBANCE_NAMES:
        return f"additive disturbance of channel {name[2:]} (eq. 37)"
    if name in ESO_NAMES:
        return eso_description(name)
    if name in ATTITUDE_REFERENCE_NAMES:
        return f"{'pitch' if name == 'theta_d' else 'roll'} reference from the attitude inverse solution (eq. 2-4)"
    if name in ESO_INPUT_NAMES:
        return (f"input u_eso fed to the ESO of channel {name[10:]} (the ESO models B0 u_eso as the input effect): "
                "true total disturbance = acceleration - B0 u_eso")
    if name in ROTOR_INPUT_NAMES:
        rotor = name.rsplit("rotor", 1)[1]
        if name.startswith("eta_"):
            return f"effectiveness of rotor {rotor} in [0, 1] (rotors coupling): the rotor delivers it times its thrust"
        return (f"stuck thrust of rotor {rotor} (rotors coupling): >= 0 replaces the rotor's thrust (stuck; 0: "
                "float), < 0 free")
    if name in MEASURED_NAMES:
        return f"measured {state_description(name[9:])} (the true state after the sensor faults and noise)"
    if name in MOTOR_NAMES:
        return (f"motor state of rotor {name[-1]} (rotors coupling): its lagged thrust before the faults, "
                "0 for the other couplings")
    raise KeyError(f"{name!r} is not an interface variable of the quadrotor FMUs")


__all__ = [
    "CHANNELS", "CONTROL_NAMES", "STATE_NAMES", "REFERENCE_CHANNELS", "REFERENCE_NAMES", "EFFECTIVENESS_NAMES",
    "DISTURBANCE_NAMES", "ESO_NAMES", "ESO_INPUT_NAMES", "ATTITUDE_REFERENCE_NAMES", "MEASURED_NAMES", "MOTOR_NAMES",
    "ROTOR_INPUT_NAMES",
    "unit_of", "description_of",
]
