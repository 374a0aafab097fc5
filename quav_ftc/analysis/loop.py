"""The linear loop of one channel: plant ``b / (s^2 + a s)`` closed by a :class:`LinearADRC`,
and the numbers reported for it (poles, margins, bandwidth, step response).

The plant is the channel of eq. (5)/(7) linearised about hover with zero rates: the
gyroscopic coupling terms vanish, gravity is a constant disturbance the ESO absorbs, and the
drag ``-KF x'/M`` (translation) or ``-KF x'/J`` (rotation) gives ``a = KF/M`` or ``KF/J``.
The disturbance ``f`` enters where the total disturbance does: ``y'' = b u - a y' + f``.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from quav_ftc.analysis.ladrc import LinearADRC
from quav_ftc.core.metrics import finite_or_none
from quav_ftc.core.params import PlantParameters
from quav_ftc.core.vocabulary import CHANNELS

#: Frequency grid for disk margins, peak sensitivity and plots [rad/s].
OMEGA = np.logspace(-3, 5, 2000)


@dataclass(frozen=True)
class ChannelPlant:
    """``y'' = b u - a y' + f`` for one channel.

    Attributes
    ----------
    b : float
        Input gain (1 for the paper's coupling, eq. 5 as printed, with no fault).
    drag : float
        Drag rate ``a`` [1/s] (0 drops the drag term).
    """

    b: float = 1.0
    drag: float = 0.0

    def __post_init__(self):
        if not (np.isfinite(self.b) and self.b != 0.0):
            raise ValueError(f"ChannelPlant.b must be finite and non-zero, got {self.b!r}")
        if not (np.isfinite(self.drag) and self.drag >= 0.0):
            raise ValueError(f"ChannelPlant.drag must be finite and >= 0, got {self.drag!r}")

    def state_space(self) -> control.StateSpace:
        """Inputs ``(u, f)``, output ``y``, states ``(y, y')``."""
        a = np.array([[0.0, 1.0], [0.0, -self.drag]])
        b = np.array([[0.0, 0.0], [self.b, 1.0]])
        return control.ss(a, b, [[1.0, 0.0]], [[0.0, 0.0]],
                          inputs=["u", "f"], outputs=["y"], states=["x1", "x2"])

    def tf(self) -> control.TransferFunction:
        """``P(s) = b / (s^2 + a s)`` from ``u`` to ``y``."""
        return control.tf([self.b], [1.0, self.drag, 0.0])


def channel_plant(channel: str, plant: PlantParameters = PlantParameters(), *,
                  b: float = 1.0, with_drag: bool = True) -> ChannelPlant:
    """The linear plant of one of :data:`CHANNELS` (drag from eq. 7: KF/M, KF/J2, KF/J1, KF/J3)."""
    if channel not in CHANNELS:
        raise ValueError(f"unknown channel {channel!r}; expected one of {CHANNELS}")
    inertia = {"X": plant.M, "Y": plant.M, "Z": plant.M,
               "theta": plant.J2, "phi": plant.J1, "psi": plant.J3}[channel]
    return ChannelPlant(b=b, drag=plant.KF / inertia if with_drag else 0.0)


def closed_loop(plant: ChannelPlant, controller: control.StateSpace) -> control.StateSpace:
    """Closed loop with inputs ``(r, f)`` and outputs ``(y, u)``.

    ``controller`` has inputs ``(r, y)`` and output ``u``: a :meth:`LinearADRC.state_space` or a
    linearised nonlinear controller.
    """
    return control.interconnect(
        [plant.state_space().copy(name="plant"), controller.copy(name="controller")],
        connections=[["plant.u", "controller.u"], ["controller.y", "plant.y"]],
        inplist=["controller.r", "plant.f"], inputs=["r", "f"],
        outlist=["plant.y", "controller.u"], outputs=["y", "u"])


def sampled_spectral_radius(plant: ChannelPlant, controller: control.StateSpace, dt: float) -> float:
    """Largest |pole| of the sampled loop: plant zero-order held, controller by forward Euler.

    Forward Euler of the controller, with its output read from the current estimate, is how the
    core samples the ESOs and, with ``feedback_discretisation = "explicit"``, eq. (15): a value
    above 1 means that sampled loop is unstable at ``dt`` even though the continuous one is not.
    """
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"sample time dt must be > 0, got {dt!r}")
    plant_d = control.c2d(plant.state_space(), dt, method="zoh")
    controller_d = control.c2d(controller, dt, method="euler")
    loop = control.interconnect(
        [plant_d.copy(name="plant"), controller_d.copy(name="controller")],
        connections=[["plant.u", "controller.u"], ["controller.y", "plant.y"]],
        inplist=["controller.r", "plant.f"], outlist=["plant.y"])
    return float(np.max(np.abs(loop.poles())))


@dataclass
class LoopAnalysis:
    """Transfer functions and figures of merit of one channel loop (loop broken at the plant input)."""

    loop: control.TransferFunction           # L = P C
    sensitivity: control.TransferFunction    # S = 1 / (1 + L)
    complementary: control.TransferFunction  # T = L / (1 + L)
    reference_to_output: control.StateSpace  # Y/R of the 2-DOF loop
    disturbance_to_output: control.StateSpace  # Y/F, F entering with the total disturbance
    poles: np.ndarray
    stable: bool
    gain_margin: float
    phase_margin_deg: float
    disk_margin: float
    disk_gain_margin: float
    disk_phase_margin_deg: float
    crossover_rad_s: float
    peak_sensitivity: float
    peak_complementary_sensitivity: float
    disturbance_peak_gain: float
    bandwidth_rad_s: float
    step: dict
    sampled_spectral_radius: float

    def summary(self) -> dict:
        """The JSON-ready numbers (poles as ``[re, im]`` pairs sorted by real part)."""
        poles = sorted(self.poles, key=lambda p: (p.real, p.imag))
        return {
            "poles": [[float(p.real), float(p.imag)] for p in poles],
            "stable": bool(self.stable),
            "gain_margin": finite_or_none(float(self.gain_margin)),
            "phase_margin_deg": finite_or_none(float(self.phase_margin_deg)),
            "disk_margin": finite_or_none(float(self.disk_margin)),
            "disk_gain_margin": finite_or_none(float(self.disk_gain_margin)),
            "disk_phase_margin_deg": finite_or_none(float(self.disk_phase_margin_deg)),
            "crossover_rad_s": finite_or_none(float(self.crossover_rad_s)),
            "peak_sensitivity": finite_or_none(float(self.peak_sensitivity)),
            "peak_complementary_sensitivity": finite_or_none(float(self.peak_complementary_sensitivity)),
            "disturbance_peak_gain": finite_or_none(float(self.disturbance_peak_gain)),
            "bandwidth_rad_s": finite_or_none(float(self.bandwidth_rad_s)),
            "step": {k: finite_or_none(float(v)) for k, v in self.step.items()},
            "sampled_spectral_radius": finite_or_none(float(self.sampled_spectral_radius)),
        }


#: Sample time of the sampled-data check [s] (the paper's 1 ms).
SAMPLE_TIME = 1e-3


def analyse_loop(plant: ChannelPlant, controller: control.StateSpace | LinearADRC,
                 omega: np.ndarray = OMEGA, *, with_step: bool = True,
                 sample_time: float = SAMPLE_TIME) -> LoopAnalysis:
    """Poles, margins, bandwidth and step response of ``plant`` closed by ``controller``.

    Parameters
    ----------
    plant : ChannelPlant
    controller : LinearADRC or control.StateSpace
        A state-space controller must have inputs ``(r, y)`` and output ``u``.
    omega : ndarray
        Frequencies [rad/s] for the disk margin and the peak sensitivity.
    with_step : bool
        Simulate the step response (the slow part; amplitude sweeps switch it off).
    sample_time : float
        For :func:`sampled_spectral_radius`.

    Notes
    -----
    ``gain_margin`` is python-control's: of all phase crossovers, the margin closest to 1 in
    log scale, so a value below 1 is a gain-*reduction* margin (the loop gain of an ADRC has
    three integrators: its phase starts at -270 deg). ``disk_margin`` is the balanced
    (skew 0) disk margin alpha; the disk gain margin is ``(1 + alpha/2)/(1 - alpha/2)``.
    Margins of an unstable closed loop are meaningless and reported as NaN. The step
    figures are for a unit reference step with the 2 % settling band.
    """
    if isinstance(controller, LinearADRC):
        controller = controller.state_space()
    if controller.ninputs != 2 or controller.noutputs != 1:
        raise ValueError("controller must have inputs (r, y) and one output u, "
                         f"got {controller.ninputs} inputs and {controller.noutputs} outputs")
    c_fb = -control.ss2tf(controller[0, 1])
    loop = control.minreal(plant.tf() * c_fb, verbose=False)
    sensitivity = control.minreal(control.feedback(1, loop), verbose=False)
    complementary = control.minreal(control.feedback(loop, 1), verbose=False)
    cl = closed_loop(plant, controller)
    poles = cl.poles()
    stable = bool(np.all(poles.real < 0.0))
    ref_to_y = cl[0, 0]
    dist_to_y = cl[0, 1]
    nan = float("nan")
    if stable:
        gm, pm, _, _, wgc, _ = control.stability_margins(loop)
        dm, dgm, dpm = control.disk_margins(loop, omega)
        ms = float(np.max(np.abs(sensitivity(1j * omega))))
        mt = float(np.max(np.abs(complementary(1j * omega))))
        # Peak |Y/F(jw)| [m per m/s^2]: the worst-case amplification of a sinusoidal disturbance.
        dist_peak = float(np.max(np.abs(control.ss2tf(dist_to_y)(1j * omega))))
        bw = float(control.bandwidth(control.ss2tf(ref_to_y)))
        step = {"disturbance_dc_gain": float(np.real(dist_to_y(1e-9j)))}
        if with_step:
            info = control.step_info(ref_to_y, timepts=step_time(poles))
            step.update({"rise_time_s": info["RiseTime"], "settling_time_s": info["SettlingTime"],
                         "overshoot_pct": info["Overshoot"], "peak": info["Peak"]})
    else:
        gm = pm = wgc = dm = dgm = dpm = ms = mt = dist_peak = bw = nan
        step = {"rise_time_s": nan, "settling_time_s": nan, "overshoot_pct": nan, "peak": nan,
                "disturbance_dc_gain": nan}
    return LoopAnalysis(loop=loop, sensitivity=sensitivity, complementary=complementary,
                        reference_to_output=ref_to_y, disturbance_to_output=dist_to_y,
                        poles=poles, stable=stable, gain_margin=float(gm),
                        phase_margin_deg=float(pm), disk_margin=float(dm),
                        disk_gain_margin=float(dgm), disk_phase_margin_deg=float(dpm),
                        crossover_rad_s=float(wgc), peak_sensitivity=ms,
                        peak_complementary_sensitivity=mt, disturbance_peak_gain=dist_peak,
                        bandwidth_rad_s=bw,
                        step=step,
                        sampled_spectral_radius=sampled_spectral_radius(plant, controller, sample_time))


def step_time(poles: np.ndarray, n: int = 4000) -> np.ndarray:
    """A time grid long enough for the slowest pole to settle and fine enough for the fastest."""
    slowest = float(np.min(np.abs(poles.real)))
    t_end = 12.0 / slowest
    return np.linspace(0.0, t_end, n)
