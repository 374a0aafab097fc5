"""Presets: every modelling and discretisation choice of a run, bundled and named.

A :class:`Preset` is frozen; derive variants with :func:`dataclasses.replace` (or
:func:`with_gains` for per-channel gains). :func:`get_preset` returns the named ones
(:data:`PRESET_NAMES`); docs/core.md explains each choice and the measurements behind it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from quav_ftc.core.params import (
    ADRCLawGains,
    FixedTimeESOGains,
    FixedTimeFeedbackGains,
    LinearESOGains,
    PlantParameters,
)
from quav_ftc.core.rotors import RotorParameters
from quav_ftc.core.vocabulary import (
    ADRC_RATE_REFERENCES,
    ATTITUDE_REFERENCE_MODES,
    CHANNELS,
    CLOSURES,
    FEEDBACK_DISCRETISATIONS,
    PLANT_COUPLINGS,
    POSITION_ESO_INPUTS,
)


def _six(value):
    return (value,) * len(CHANNELS)


@dataclass(frozen=True)
class Preset:
    """Everything a run needs besides the scenario.

    Attributes
    ----------
    name, description : str
        Identification; the description says what the preset is for.
    plant : PlantParameters
        Rigid-body parameters (Table 1).
    coupling : {"paper", "rigid_body", "rotors"}
        Translation coupling of :class:`~quav_ftc.core.plant.Plant`, or ``rotors``:
        :class:`~quav_ftc.core.rotors.RotorPlant`.
    sample_time : float
        Controller sample time [s] (the paper: 1 ms). A scenario's own sample time wins.
    plant_substeps : int
        Classical RK4 steps of the plant per sample (inputs zero-order held).
    eso : tuple of 6 FixedTimeESOGains
        Fixed-time ESO (eq. 11) per channel, used by cc1 and cc2.
    eso_substeps : int
        Forward-Euler sub-steps of every ESO per sample.
    feedback : tuple of 6 FixedTimeFeedbackGains
        Eq. (15) per channel, used by cc2.
    feedback_discretisation : {"implicit", "explicit"}
        ``explicit`` samples eq. (15) at the start of the interval (as printed);
        ``implicit`` holds the value that makes the sampled error dynamics backward Euler
        (:func:`~quav_ftc.core.laws.implicit_fixed_time_feedback`).
    closure : {"input_gain", "law_gain"}
        How Z3 and B0 enter the applied input for cc1 and cc2 (:data:`CLOSURES`).
    linear_eso : tuple of 6 LinearESOGains
        Linear ESO (eq. 10) per channel, used by adrc (its b0 is the closure's divisor).
    adrc_law : tuple of 6 ADRCLawGains
        ADRC law and tracking differentiator per channel, used by adrc and cc1.
    adrc_rate_reference : {"td", "none"}
        The ADRC law's rate reference (:data:`ADRC_RATE_REFERENCES`).
    attitude_reference : {"tracking_differentiator", "zero"}
        cc2's theta_d, phi_d derivatives: a Han TD on the AISC output (its v1, v2, fhan are the
        reference and its derivatives) or the raw AISC output with zero derivatives.
    attitude_td_R, attitude_td_h0 : float
        Speed and filter factor of that TD.
    position_eso_input : {"commanded", "realised"}
        :data:`POSITION_ESO_INPUTS`.
    min_vertical_accel : float
        Lower bound [m/s^2] on U_Z fed to the AISC (the thrust can only push upwards).
    max_tilt : float
        Bound [rad] on |theta_d| and |phi_d|.
    input_limits : tuple of 6 float
        Bound on |u| of each channel's applied input (U_X, U_Y, U_Z, U_theta, U_phi, U_psi);
        inf = unbounded. The ESOs are fed the bounded value.
    hover_initial_estimate : bool
        Start the Z channel's Z3 at its hover value (gravity) instead of 0
        (:meth:`~quav_ftc.core.controllers.Controller.reset`).
    rotors : RotorParameters
        The rotors of the ``rotors`` coupling (unused by the others).
    """

    name: str = "custom"
    description: str = ""
    plant: PlantParameters = field(default_factory=PlantParameters)
    coupling: str = "paper"
    sample_time: float = 1e-3
    plant_substeps: int = 1
    eso: tuple = _six(FixedTimeESOGains())
    eso_substeps: int = 1
    feedback: tuple = _six(FixedTimeFeedbackGains())
    feedback_discretisation: str = "implicit"
    closure: str = "law_gain"
    linear_eso: tuple = _six(LinearESOGains())
    adrc_law: tuple = _six(ADRCLawGains())
    adrc_rate_reference: str = "td"
    attitude_reference: str = "tracking_differentiator"
    attitude_td_R: float = 200.0
    attitude_td_h0: float = 0.005
    position_eso_input: str = "commanded"
    min_vertical_accel: float = 0.98
    max_tilt: float = math.radians(60.0)
    hover_initial_estimate: bool = True
    input_limits: tuple = _six(math.inf)
    rotors: RotorParameters = field(default_factory=RotorParameters)

    def __post_init__(self) -> None:
        choices = {
            "coupling": PLANT_COUPLINGS,
            "feedback_discretisation": FEEDBACK_DISCRETISATIONS,
            "closure": CLOSURES,
            "adrc_rate_reference": ADRC_RATE_REFERENCES,
            "attitude_reference": ATTITUDE_REFERENCE_MODES,
            "position_eso_input": POSITION_ESO_INPUTS,
        }
        for name, options in choices.items():
            if getattr(self, name) not in options:
                raise ValueError(f"preset {self.name!r}: {name} must be one of {options}, got {getattr(self, name)!r}")
        for name in ("eso", "feedback", "linear_eso", "adrc_law"):
            if len(getattr(self, name)) != len(CHANNELS):
                raise ValueError(f"preset {self.name!r}: {name} needs one entry per channel {CHANNELS}")
        if not (math.isfinite(self.sample_time) and self.sample_time > 0):
            raise ValueError(f"preset {self.name!r}: sample_time must be > 0, got {self.sample_time!r}")
        for name in ("plant_substeps", "eso_substeps"):
            if int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 1:
                raise ValueError(f"preset {self.name!r}: {name} must be an integer >= 1, got {getattr(self, name)!r}")
        if len(self.input_limits) != len(CHANNELS) or not all(v > 0 for v in self.input_limits):
            raise ValueError(f"preset {self.name!r}: input_limits needs 6 positive bounds, got {self.input_limits!r}")
        if not 0.0 < self.max_tilt < math.pi / 2:
            raise ValueError(f"preset {self.name!r}: max_tilt must be in (0, pi/2), got {self.max_tilt!r}")


def with_gains(preset: Preset, kind: str, channels, **changes) -> Preset:
    """A copy of ``preset`` with fields of the ``kind`` gains (``eso``, ``feedback``, ``linear_eso``,
    ``adrc_law``) replaced on the named ``channels`` (e.g. ``("X", "Y", "Z")``)."""
    gains = list(getattr(preset, kind))
    for channel in channels:
        i = CHANNELS.index(channel)
        gains[i] = dataclasses.replace(gains[i], **changes)
    return dataclasses.replace(preset, **{kind: tuple(gains)})


def _paper() -> Preset:
    return Preset(
        name="paper",
        description="eq. (5) coupling, Table 1 gains, B0 = 0.09 read as the law-to-acceleration gain, implicit eq. (15), 1 ms",
        closure="law_gain",
    )


#: The rigid_body time scales relative to the paper tuning: the X and Y loops run
#: ``RIGID_BODY_POSITION_SLOWDOWN`` times slower, the theta and phi loops
#: ``1 / RIGID_BODY_ATTITUDE_SPEEDUP`` times (i.e. faster); Z and psi keep the paper tuning.
RIGID_BODY_POSITION_SLOWDOWN = 4.0
RIGID_BODY_ATTITUDE_SPEEDUP = 4.0


def _rigid_body() -> Preset:
    # Time-scale separation (docs/core.md): X and Y act through the attitude, so their loops
    # (fixed-time ESO, eq. 15, linear ESO, ADRC law and TD) are the paper's time-scaled 4x
    # slower, and the theta/phi loops 4x faster, a 16x separation; the attitude loops then look
    # nearly instantaneous to the X/Y loops whose virtual controls they realise. Z (thrust acts
    # directly) and psi keep the paper tuning. The position ESOs are fed the commanded virtual
    # controls, so the attitude's lag is part of their total disturbance and is compensated
    # (feeding the realised ones made cc2 diverge when rho_phi reaches 0, docs/core.md).
    paper = _paper()
    scale = (RIGID_BODY_POSITION_SLOWDOWN,) * 2 + (1.0,) + (1.0 / RIGID_BODY_ATTITUDE_SPEEDUP,) * 2 + (1.0,)
    return dataclasses.replace(
        paper,
        name="rigid_body",
        description="thrust-vector coupling, X/Y loops 4x slower and theta/phi loops 4x faster than the paper tuning, 1 ms",
        coupling="rigid_body",
        position_eso_input="commanded",
        attitude_reference="zero",
        max_tilt=1.0,
        eso=tuple(g.time_scaled(k) for g, k in zip(paper.eso, scale)),
        feedback=tuple(g.time_scaled(k) for g, k in zip(paper.feedback, scale)),
        linear_eso=tuple(dataclasses.replace(g, wo=g.wo / k) for g, k in zip(paper.linear_eso, scale)),
        adrc_law=tuple(dataclasses.replace(g, wc=g.wc / k, R=g.R / k**2) for g, k in zip(paper.adrc_law, scale)),
    )


def _paper_variants() -> dict:
    """The paper preset and the literal readings it is compared with (docs/core.md)."""
    paper = _paper()

    def variant(name, description, unit_b0=False, **changes):
        preset = dataclasses.replace(paper, name=name, description=description, **changes)
        return with_gains(preset, "eso", CHANNELS, B0=1.0) if unit_b0 else preset

    variants = [
        variant("paper_explicit", "paper with eq. (15) sampled explicitly, as printed", feedback_discretisation="explicit"),
        variant("paper_input_gain", "standard closure u = (U0 + r'' - Z3)/B0 with B0 = 0.09, implicit eq. (15)",
                closure="input_gain"),
        variant("paper_input_gain_explicit", "the literal reading: standard closure, B0 = 0.09, explicit eq. (15)",
                closure="input_gain", feedback_discretisation="explicit"),
        variant("paper_unit_b0", "standard closure with B0 = 1 (the plant's input gain), implicit eq. (15)",
                unit_b0=True, closure="input_gain"),
        variant("paper_unit_b0_explicit", "standard closure, B0 = 1, explicit eq. (15) (the period-2 chattering case of docs/core.md)",
                unit_b0=True, closure="input_gain", feedback_discretisation="explicit"),
    ]
    return {"paper": paper, **{v.name: v for v in variants}}


def _all_presets() -> dict:
    presets = _paper_variants()
    presets["rigid_body"] = _rigid_body()
    return presets


PRESET_NAMES = tuple(_all_presets())


def _rotor_presets() -> dict:
    """The ``rotors`` coupling with the rigid_body tuning (``rotors``) and with Table 1's (``rotors_paper``)."""
    rigid, paper = _rigid_body(), _paper()
    return {
        "rotors": dataclasses.replace(
            rigid, name="rotors", coupling="rotors",
            description="four-rotor F450-class airframe (quav_ftc.core.rotors) with the rigid_body tuning, 1 ms"),
        "rotors_paper": dataclasses.replace(
            paper, name="rotors_paper", coupling="rotors",
            description="four-rotor F450-class airframe with the paper preset's tuning (Table 1), 1 ms"),
    }


#: Presets of the core only: :func:`get_preset` knows them, the FMUs' Preset enumeration (:data:`PRESET_NAMES`)
#: does not (the FMUs run them from every parameter set explicitly: the .ssp's parameter set ``rotors``).
CORE_PRESET_NAMES = tuple(_rotor_presets())


def get_preset(name: str) -> Preset:
    """The named preset (:data:`PRESET_NAMES` or :data:`CORE_PRESET_NAMES`)."""
    presets = {**_all_presets(), **_rotor_presets()}
    if name not in presets:
        raise ValueError(f"unknown preset {name!r}; choose one of {tuple(presets)}")
    return presets[name]
