"""A better tuning of the X/Y and theta/phi loops for the ``rigid_body`` coupling, by a stated search.

**What is tuned.** The paper's structure (eq. 11, eq. 15, the ADRC law) is kept, and so are Table 1's
gains up to an exact time scaling per loop: a loop ``c`` times slower has the gains
``FixedTimeESOGains.time_scaled(c)`` / ``FixedTimeFeedbackGains.time_scaled(c)`` (linear ESO
``wo / c``, ADRC law ``wc / c`` and TD ``R / c^2``). The ``rigid_body`` preset is the point
``c = (4, 4, 1/4, 1/4)`` of the four time scales :data:`TIME_SCALES`: X and Y observers and laws
4 times slower, theta and phi observers and laws 4 times faster than Table 1; Z and psi keep Table 1.
The search varies the four scales separately, so the observer of a loop may run faster than its law.

**Cost** (:func:`evaluate`): RMSE of X plus RMSE of Y [m] over the evaluation window of
:mod:`quav_ftc.core.metrics` (t >= 5 s), the worst over a set of scenarios (tools/tune_rigid_body.py:
both paper fault cases, 50 s; a first search on the constant case alone found gains far better there
that diverged or flew off under the time-varying fault, where rho_phi reaches 0).
Guards: a run that diverges, or whose theta/phi input chatters more than ``chatter_factor`` times the
starting point's (total variation per second of U_theta, U_phi), costs :data:`PENALTY` (more than
any run that stays bounded) plus the excess, so the search is pushed back but still sees a slope.

**Search** (:func:`tune`): scipy's bounded Nelder-Mead on ``log2`` of the scales, from the
``rigid_body`` point with an initial simplex of one octave per scale, at most ``max_evaluations``
runs. It is deterministic (no random draw, nothing to seed); the evaluations are cached so a
repeated point is not run twice.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from quav_ftc.core.metrics import MetricSettings, run_metrics, total_variation_rate, window_mask
from quav_ftc.core.presets import Preset, get_preset
from quav_ftc.core.simulator import DIVERGENCE_LIMITS, simulate
from quav_ftc.core.vocabulary import CHANNELS
from quav_ftc.cosim.system import read_parameter_file
from quav_ftc.cosim.values import parse_value
from quav_ftc.fmus.parameters import resolve_preset

#: The tuned Controller parameter sets shipped with the package (``quav-ftc build --parameter-set``).
TUNED_PARAMETER_SETS = Path(__file__).resolve().parents[1] / "data" / "parameter_sets"

#: The four time scales (how many times slower than Table 1): X/Y observer, X/Y law, theta/phi observer, theta/phi law.
TIME_SCALES = ("eso_xy", "law_xy", "eso_att", "law_att")
#: The ``rigid_body`` preset's scales.
RIGID_BODY_SCALES = (4.0, 4.0, 0.25, 0.25)
#: Search bounds on log2 of each scale: X/Y loops from 4 times faster to 32 times slower than Table 1,
#: theta/phi loops from 32 times faster to 8 times slower (a first search with 1..32 and 1/16..2 ended
#: on those bounds).
LOG2_BOUNDS = ((-2.0, 5.0), (-2.0, 5.0), (-5.0, 3.0), (-5.0, 3.0))
#: Cost [m] of a run that diverges or chatters beyond the guard (plus the excess): above any run that
#: stays within the simulator's position limit, whose X and Y RMSE are each below that limit.
PENALTY = 2.0 * DIVERGENCE_LIMITS[0]
#: Most evaluations a search may be asked for.
MAX_EVALUATIONS = 500

_XY = (CHANNELS.index("X"), CHANNELS.index("Y"))
_ATTITUDE = (CHANNELS.index("theta"), CHANNELS.index("phi"))


def scaled_preset(scales, name: str = "rigid_body_tuned", base: str = "rigid_body") -> Preset:
    """The preset ``base`` with Table 1's X/Y and theta/phi gains time-scaled by ``scales``.

    ``scales`` are the four factors of :data:`TIME_SCALES` (how many times slower than Table 1);
    :data:`RIGID_BODY_SCALES` gives the shipped ``rigid_body`` preset's gains exactly. ``base``
    supplies everything else (coupling, attitude reference, tilt bound): ``rigid_body``, or ``rotors``
    (the rotor-level plant with the rigid_body tuning).
    """
    scales = tuple(float(s) for s in scales)
    if len(scales) != len(TIME_SCALES) or not all(math.isfinite(s) and s > 0.0 for s in scales):
        raise ValueError(f"need {len(TIME_SCALES)} positive finite time scales {TIME_SCALES}, got {scales!r}")
    paper, base = get_preset("paper"), get_preset(base)
    eso, feedback = list(paper.eso), list(paper.feedback)
    linear_eso, adrc_law = list(paper.linear_eso), list(paper.adrc_law)
    for channels, c_eso, c_law in ((_XY, scales[0], scales[1]), (_ATTITUDE, scales[2], scales[3])):
        for i in channels:
            eso[i] = paper.eso[i].time_scaled(c_eso)
            linear_eso[i] = dataclasses.replace(paper.linear_eso[i], wo=paper.linear_eso[i].wo / c_eso)
            feedback[i] = paper.feedback[i].time_scaled(c_law)
            law = paper.adrc_law[i]
            adrc_law[i] = dataclasses.replace(law, wc=law.wc / c_law, R=law.R / c_law**2)
    description = f"{base.name} with time scales " + ", ".join(f"{n} {s:.4g}" for n, s in zip(TIME_SCALES, scales))
    return dataclasses.replace(base, name=name, description=description, eso=tuple(eso), feedback=tuple(feedback),
                               linear_eso=tuple(linear_eso), adrc_law=tuple(adrc_law))


def attitude_chatter(result, start: float) -> float:
    """Largest total variation per second of U_theta, U_phi over ``t >= start``."""
    mask = window_mask(result.t, start)
    t = result.t[mask]
    rates = [total_variation_rate(t, result.control[mask, 1 + i]) for i in _ATTITUDE]
    return max(math.inf if r is None else r for r in rates)


@dataclasses.dataclass
class Evaluation:
    """One point of the search: its scales, cost [m], per scenario the X and Y RMSE [m], the largest
    attitude chatter [1/s] and the status (``ok`` or the first failure)."""

    scales: tuple
    cost: float
    rmse_xy: list
    chatter: float | None
    status: str


def evaluate(scales, controller: str, scenarios, chatter_limit: float = math.inf,
             base: str = "rigid_body") -> Evaluation:
    """The cost function: run every scenario with :func:`scaled_preset` and score the worst (module docstring).

    ``cost`` is the largest ``rmse_x + rmse_y`` [m] over ``scenarios`` inside the guards; ``2 PENALTY``
    if a run diverges; :data:`PENALTY` + ln(chatter / chatter_limit) when the theta/phi inputs
    chatter beyond ``chatter_limit`` in some run.
    """
    preset = scaled_preset(scales, base=base)
    rmse_xy, chatter = [], 0.0
    for scenario in scenarios:
        result = simulate(scenario, preset, controller)
        if result.status != "ok":
            return Evaluation(tuple(scales), 2.0 * PENALTY, rmse_xy, None,
                              f"{getattr(scenario, 'name', '')}: {result.status}: {result.message}")
        metrics = run_metrics(result, scenario)
        rmse_xy.append((metrics["X"]["rmse"], metrics["Y"]["rmse"]))
        chatter = max(chatter, attitude_chatter(result, MetricSettings().transient_end))
    cost = max(x + y for x, y in rmse_xy)
    if chatter > chatter_limit:
        cost = PENALTY + math.log(chatter / chatter_limit)
    return Evaluation(tuple(scales), float(cost), rmse_xy, chatter, "ok")


def tune(controller: str, scenarios, *, max_evaluations: int = 60, chatter_factor: float = 10.0,
         start=RIGID_BODY_SCALES, base: str = "rigid_body") -> dict:
    """Bounded Nelder-Mead over the four time scales (module docstring) of :func:`scaled_preset` of ``base``.

    Returns
    -------
    dict
        ``baseline``: the :class:`Evaluation` at ``start``; ``best``: the best one seen;
        ``evaluations``: every one in order; ``chatter_limit``; ``message`` of the optimiser.
    """
    if not 1 <= int(max_evaluations) <= MAX_EVALUATIONS:
        raise ValueError(f"max_evaluations must be in 1..{MAX_EVALUATIONS}, got {max_evaluations!r}")
    if not (math.isfinite(chatter_factor) and chatter_factor >= 1.0):
        raise ValueError(f"chatter_factor must be >= 1, got {chatter_factor!r}")
    scenarios = tuple(scenarios)
    baseline = evaluate(start, controller, scenarios, base=base)
    if baseline.status != "ok":
        raise ValueError(f"the starting point {start} does not run: {baseline.status}")
    limit = chatter_factor * baseline.chatter
    cache = {tuple(np.round(np.log2(start), 12)): baseline}
    evaluations = [baseline]

    def cost(log_scales):
        key = tuple(np.round(log_scales, 12))
        if key not in cache:
            if len(evaluations) >= max_evaluations:
                return PENALTY * 10.0  # budget spent: stop the optimiser from going anywhere new
            cache[key] = evaluate(tuple(float(2.0**v) for v in log_scales), controller, scenarios, limit, base)
            evaluations.append(cache[key])
        return cache[key].cost

    x0 = np.log2(np.asarray(start, dtype=float))
    simplex = np.vstack([x0] + [x0 + np.eye(len(x0))[i] * (1.0 if x0[i] < LOG2_BOUNDS[i][1] else -1.0)
                                for i in range(len(x0))])
    simplex = np.clip(simplex, [b[0] for b in LOG2_BOUNDS], [b[1] for b in LOG2_BOUNDS])
    outcome = minimize(cost, x0, method="Nelder-Mead", bounds=LOG2_BOUNDS,
                       options={"initial_simplex": simplex, "maxfev": int(max_evaluations), "xatol": 0.02,
                                "fatol": 1e-6})
    best = min(evaluations, key=lambda e: e.cost)
    return {"baseline": baseline, "best": best, "evaluations": evaluations, "chatter_limit": limit,
            "message": str(outcome.message)}


def preset_from_ssv(path) -> Preset:
    """The preset a Controller ``.ssv`` stands for, resolved as the Controller FMU resolves it."""
    binding = read_parameter_file(path)
    values = {p.name: parse_value(p.type, p.value) for p in binding.parameters}
    return resolve_preset(values["preset"], values)


#: The channels :func:`rmse_row` reports.
REPORTED = ("X", "Y", "Z", "theta", "phi", "psi")


def rmse_row(scenario, preset, controller: str) -> dict:
    """``{"status": "ok", channel: RMSE ...}`` of one core run, or ``{"status": "<status>: <message>"}``."""
    result = simulate(scenario, preset, controller)
    if result.status != "ok":
        return {"status": f"{result.status}: {result.message}"}
    metrics = run_metrics(result, scenario)
    return {"status": "ok", **{c: metrics[c]["rmse"] for c in REPORTED}}
