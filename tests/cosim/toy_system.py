"""A three-component toy loop with a closed-form sampled-data solution, for testing the master.

Source (continuous) r(t) = a + b t -> Ctl (sampled) u = kp (r - x) -> Plant (continuous)
x' = u + d with d = r: with the inputs held over each step, x_{k+1} = x_k + h (u_k + r(t_k)).
"""

from __future__ import annotations

from quav_ftc.cosim.ssp_files import pack_ssp, ssd_text, ssv_text
from quav_ftc.cosim.system import ComponentDescription

#: Component-independent FMU name -> slave file stem in tests/cosim/slaves.
TOY_SLAVES = {"RampSource": "ramp_source", "SampledGain": "sampled_gain", "Integrator": "integrator"}
CONNECTIONS = [("Source", "r", "Ctl", "r"), ("Plant", "x", "Ctl", "y"), ("Ctl", "u", "Plant", "u"),
               ("Source", "r", "Plant", "d")]
#: Parameters of the closed-form solution (the .ssv values).
A, B, KP, X0 = 0.5, 2.0, 5.0, 0.25


def components(sampled: bool = True) -> list:
    # Plant first: the master must derive the order from the connections, not from the SSD.
    return [
        ComponentDescription("Plant", "resources/Integrator.fmu", ["u", "d"], ["x"], ["resources/default.Plant.ssv"]),
        ComponentDescription("Source", "resources/RampSource.fmu", [], ["r"]),
        ComponentDescription("Ctl", "resources/SampledGain.fmu", ["r", "y"], ["u"], ["resources/default.Ctl.ssv"],
                      sampled=sampled),
    ]


def toy_resources(fmus: dict) -> dict:
    return {
        **{f"resources/{name}.fmu": path for name, path in fmus.items()},
        "resources/default.Plant.ssv": ssv_text("default", {"x0": X0}).encode(),
        "resources/default.Ctl.ssv": ssv_text("default", {"kp": KP}).encode(),
        "resources/fast.Ctl.ssv": ssv_text("fast", {"kp": 2 * KP}).encode(),
    }


def make_toy_ssp(path, fmus: dict, *, ssd: str | None = None, resources: dict | None = None, stop_time=1.0,
                 step_size=0.1):
    """Pack the toy system (or a variant: replaced SSD text, extra/replaced resources)."""
    text = ssd if ssd is not None else ssd_text("toy", components(), CONNECTIONS, stop_time=stop_time,
                                                 step_size=step_size)
    return pack_ssp(path, text, {**toy_resources(fmus), **(resources or {})})


def expected_loop(steps: int, h: float, kp: float = KP, delayed: bool = False, period: int = 1):
    """``(x, u)`` rows k = 0..steps of the toy loop; ``delayed``: the plant applies the previous u (Jacobi);
    ``period``: the controller samples every ``period`` steps and holds u in between (a clocked controller)."""
    x, xs, us = X0, [], []
    u_applied = u = kp * (A - X0)  # Jacobi's first step applies the initial output u(x0, r0)
    for k in range(steps + 1):
        r = A + B * (k * h)
        if k % period == 0:
            u = kp * (r - x)
        applied = u_applied if delayed else u
        xs.append(x)
        us.append(applied)
        x = x + h * (applied + r)
        u_applied = u
    return xs, us
