"""The project's vocabulary: every name a user chooses or reads, defined once and imported everywhere.

Channels and signal names are the order of every 6-vector, state row and control row in the
project (the core, the FMU interface, the SSP system, the tables); the choices are the values of
every selector a preset, a scenario, a campaign or an FMU parameter takes. A module that needs one
of these imports it from here instead of spelling it out.
"""

from __future__ import annotations

#: The six channels, in the order of every 6-vector in this project.
CHANNELS = ("X", "Y", "Z", "theta", "phi", "psi")
POSITION_CHANNELS = ("X", "Y", "Z")
ATTITUDE_CHANNELS = ("theta", "phi", "psi")
#: Channels with a reference trajectory (eq. 38): the positions and the yaw.
REFERENCE_CHANNELS = ("X", "Y", "Z", "psi")
#: The attitude references the controller's AISC computes (eq. 16).
ATTITUDE_REFERENCE_NAMES = ("theta_d", "phi_d")
#: The 12 plant states: the channels, then their rates.
STATE_NAMES = CHANNELS + tuple(f"{c}_dot" for c in CHANNELS)
#: The 7 applied inputs: total thrust, then the six channels' virtual controls.
CONTROL_NAMES = ("U1", "U_X", "U_Y", "U_Z", "U_theta", "U_phi", "U_psi")

#: The controllers: classic ADRC, composite controller 1 (ADRC law + fixed-time ESO) and 2 (the paper's).
CONTROLLERS = ("adrc", "cc1", "cc2")
#: The paper's fault cases of section 4.
FAULT_CASES = ("none", "constant", "time_varying")
#: Time profiles of a fault's effectiveness loss.
FAULT_PROFILES = ("step", "ramp", "sine", "intermittent")
#: Where a sine fault's time starts: t = 0 or the fault onset.
SINE_TIME_ORIGINS = ("absolute", "since_onset")
#: Plant couplings: eq. (5) as printed, or the rigid body the paper derives it from.
COUPLINGS = ("paper", "rigid_body")
#: Every coupling of the core (and the Plant FMU's choices): COUPLINGS (12-state plants) and ``rotors``,
#: the rigid body driven by four lagged, saturating, possibly faulty rotors (quav_ftc.core.rotors).
PLANT_COUPLINGS = COUPLINGS + ("rotors",)
#: How the ESO's Z3 and B0 enter the applied input (eq. 15 contains neither).
#: ``input_gain``: B0 is the observer's estimate of the channel's input gain, the standard ADRC
#: closure ``u = (U0 + r'' - Z3) / B0`` and the ESO is fed ``u`` (its ``B0 u`` term models the
#: input's effect; Z3 absorbs the rest, ``(rho - B0) u``).
#: ``law_gain``: B0 is the gain from eq. (15)'s output U to the channel's acceleration, so the
#: applied input is ``u = B0 U0 + r'' - Z3`` (cc2) and the ESO is fed ``U = u / B0`` (its
#: ``B0 U`` is then exactly the applied input); an ADRC law already yields an acceleration
#: ``a0``, so cc1 applies ``u = a0 - Z3`` and feeds ``u / B0``.
CLOSURES = ("input_gain", "law_gain")
#: How eq. (15) is sampled.
FEEDBACK_DISCRETISATIONS = ("explicit", "implicit")
#: The ADRC law's rate reference: Han's TD output v2 (``td``) or 0 as printed in eq. (10) (``none``).
ADRC_RATE_REFERENCES = ("td", "none")
#: Sources of the attitude references' derivatives (theta_d, phi_d come from the AISC).
ATTITUDE_REFERENCE_MODES = ("tracking_differentiator", "zero")
#: What the position ESOs are fed as their input: the commanded virtual control, or the one the
#: thrust actually realises through the measured attitude (rigid_body coupling).
POSITION_ESO_INPUTS = ("commanded", "realised")

__all__ = [
    "ADRC_RATE_REFERENCES", "ATTITUDE_CHANNELS", "ATTITUDE_REFERENCE_MODES", "ATTITUDE_REFERENCE_NAMES", "CHANNELS",
    "CLOSURES", "CONTROLLERS", "CONTROL_NAMES", "COUPLINGS", "FAULT_CASES", "FAULT_PROFILES",
    "FEEDBACK_DISCRETISATIONS", "PLANT_COUPLINGS", "POSITION_CHANNELS", "POSITION_ESO_INPUTS", "REFERENCE_CHANNELS",
    "SINE_TIME_ORIGINS", "STATE_NAMES",
]
