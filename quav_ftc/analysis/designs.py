"""The designs compared per channel, as :class:`LinearADRC` or linearised state-space controllers.

Names (keys of ``analysis.json``):

- ``ladrc_baseline``: the linear part of the ADRC baseline (eq. 10) of the simulations, its
  tracking differentiator left out (a reference prefilter, outside the loop);
- ``ft_linear_limit@R``: linearisation (a) of the fixed-time design;
- ``ft_describing@R``: linearisation (b), describing-function gains at the match amplitude;
- ``ft_tangent@R``: linearisation (c), ``control.linearize`` of the nonlinear channel;
- ``ladrc_matched@R``: the fair LADRC counterpart, bandwidths matched to ``ft_describing@R``.

``R`` names a *reading* of the paper: a core preset (:mod:`quav_ftc.core.presets`) whose ESO and
eq. (15) gains and closure are used. The defaults are ``paper`` (Table 1, ``B0 = 0.09`` read as
the gain from the law's output to the acceleration, closure ``law_gain``), ``paper_input_gain``
(``B0 = 0.09`` as the input gain of the standard closure) and ``paper_unit_b0`` (standard closure,
``B0 = 1``, the plant's actual input gain). The presets' discretisation choices (explicit or
implicit eq. 15, sample time) do not enter: this analysis is in continuous time.
"""

from __future__ import annotations

from dataclasses import dataclass

import control

from quav_ftc.analysis.fixed_time import equivalent_design, linear_limit, matched_ladrc
from quav_ftc.analysis.ladrc import LinearADRC
from quav_ftc.analysis.nonlinear import OperatingPoint, linearize_controller
from quav_ftc.core.params import FixedTimeESOGains, FixedTimeFeedbackGains
from quav_ftc.core.presets import Preset, get_preset
from quav_ftc.core.vocabulary import CHANNELS

#: The presets the fixed-time designs are evaluated under, and the one the baseline comes from.
DEFAULT_READINGS = ("paper", "paper_input_gain", "paper_unit_b0")
BASELINE_PRESET = "paper"


@dataclass(frozen=True)
class Reading:
    """The fixed-time gains and closure of one channel under one preset."""

    name: str
    eso: FixedTimeESOGains
    law: FixedTimeFeedbackGains
    closure: str

    @classmethod
    def from_preset(cls, preset: Preset, channel: str) -> "Reading":
        i = CHANNELS.index(channel)
        return cls(preset.name, preset.eso[i], preset.feedback[i], preset.closure)

    def describe(self) -> str:
        return f"B0 = {self.eso.B0:g}, closure {self.closure}"


@dataclass(frozen=True)
class Design:
    """One named controller: ``linear`` when it is a LADRC, else a linearised state-space system."""

    name: str
    description: str
    b0: float
    linear: LinearADRC | None = None
    state_space: control.StateSpace | None = None

    def controller(self) -> control.StateSpace:
        return self.linear.state_space() if self.linear is not None else self.state_space


@dataclass(frozen=True)
class DesignSettings:
    """What the designs are built from.

    Attributes
    ----------
    readings : tuple of str
        Preset names of the fixed-time readings (:data:`DEFAULT_READINGS`).
    baseline : str
        Preset whose linear ESO and ADRC law give ``ladrc_baseline``.
    match_amplitude : float
        Error amplitude of the describing-function design and of the matched LADRC.
    operating_point : OperatingPoint
        Where ``ft_tangent`` is linearised.
    eps : float
        Finite-difference step of ``ft_tangent``.
    """

    readings: tuple[str, ...] = DEFAULT_READINGS
    baseline: str = BASELINE_PRESET
    match_amplitude: float = 0.01
    operating_point: OperatingPoint = OperatingPoint()
    eps: float = 1e-8

    def __post_init__(self):
        if not self.match_amplitude > 0.0:
            raise ValueError(f"match_amplitude must be > 0, got {self.match_amplitude!r}")
        if not self.eps > 0.0:
            raise ValueError(f"eps must be > 0, got {self.eps!r}")
        if not self.readings:
            raise ValueError("at least one reading (preset name) is needed")
        for name in (*self.readings, self.baseline):
            get_preset(name)  # raises ValueError naming the valid presets

    def channel_readings(self, channel: str) -> list[Reading]:
        return [Reading.from_preset(get_preset(name), channel) for name in self.readings]

    def baseline_design(self, channel: str) -> LinearADRC:
        """The ADRC baseline's linear ESO + law (its closure divides by the ESO's ``b0``)."""
        preset = get_preset(self.baseline)
        i = CHANNELS.index(channel)
        eso, law = preset.linear_eso[i], preset.adrc_law[i]
        return LinearADRC.from_bandwidths(eso.wo, law.wc, eso.b0)


def build_designs(settings: DesignSettings, channel: str) -> list[Design]:
    """Every design of the comparison for one channel, in table order."""
    s = settings
    base = s.baseline_design(channel)
    wo, wc = base.equivalent_bandwidths()
    designs = [Design("ladrc_baseline",
                      f"ADRC baseline ({s.baseline}), linear part: wo = {wo:g}, wc = {wc:g}, b0 = {base.b0:g}",
                      base.b0, linear=base)]
    x = s.match_amplitude
    point = s.operating_point
    for r in s.channel_readings(channel):
        tag, how = f"@{r.name}", r.describe()
        lin = linearize_controller(point, s.eps, r.eso, r.law, r.closure)
        limit = linear_limit(r.eso, r.law, r.closure)
        designs += [
            Design("ft_linear_limit" + tag, f"fixed-time, (a) linear limit A = B = eta = 1; {how}",
                   limit.b0, linear=limit),
            Design("ft_describing" + tag, f"fixed-time, (b) describing-function gains at X = {x:g}; {how}",
                   limit.b0, linear=equivalent_design(r.eso, r.law, x, r.closure)),
            Design("ft_tangent" + tag,
                   f"fixed-time, (c) control.linearize at x1 = {point.tracking_error:g}, "
                   f"x2 = {point.rate_error:g}, E1 = {point.observer_error:g}, eps = {s.eps:g}; {how}",
                   limit.b0, state_space=lin),
            Design("ladrc_matched" + tag, f"LADRC with the equivalent bandwidths of (b) at X = {x:g}; {how}",
                   limit.b0, linear=matched_ladrc(r.eso, r.law, x, r.closure)),
        ]
    return designs
