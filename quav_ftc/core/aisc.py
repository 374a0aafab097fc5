"""Attitude inverse solution calculation (AISC), eq. (2)-(4), and the thrust-vector relations it inverts.

:func:`attitude_inverse` is the AISC the controllers run, including their floor on U_Z and bound on
the tilt.

With thrust ``U1`` [N] and mass ``M`` the thrust-vector relations are
``U_X = (cos phi sin theta cos psi + sin phi sin psi) U1/M``,
``U_Y = (cos phi sin theta sin psi - sin phi cos psi) U1/M``,
``U_Z = cos phi cos theta U1/M`` (accelerations). The paper's eq. (2) writes ``U1 = U_Z/(cos phi cos theta)``,
i.e. thrust per unit mass; here U1 is a force, so ``U1 = M U_Z/(cos phi cos theta)``.
"""

from __future__ import annotations

import math


def thrust_vector(U1: float, theta: float, phi: float, psi: float, mass: float) -> tuple[float, float, float]:
    """``(U_X, U_Y, U_Z)``: the acceleration a thrust ``U1`` produces at attitude ``(theta, phi, psi)``."""
    a = U1 / mass
    cp, sp = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cs, ss = math.cos(psi), math.sin(psi)
    return (cp * st * cs + sp * ss) * a, (cp * st * ss - sp * cs) * a, cp * ct * a


def attitude_inverse(
    U_X: float, U_Y: float, U_Z: float, psi: float, mass: float, theta_for_roll: float | None = None,
    min_vertical_accel: float = 0.0, tan_max_tilt: float = math.inf,
) -> tuple[float, float, float]:
    """Eq. (3), (4) and (2): desired pitch, roll and the thrust realising ``(U_X, U_Y, U_Z)`` at yaw ``psi``.

    This is the AISC the controllers run every sample
    (:meth:`~quav_ftc.core.controllers.Controller.step`, with ``theta_for_roll=None``,
    ``min_vertical_accel=Preset.min_vertical_accel`` and ``tan_max_tilt=tan(Preset.max_tilt)``).
    With ``U_Z* = max(U_Z, min_vertical_accel)`` (a NaN ``U_Z`` gives ``min_vertical_accel``) and
    ``clip(t) = min(max(t, -tan_max_tilt), tan_max_tilt)``:

    ``theta_d = atan(clip((U_X cos psi + U_Y sin psi)/U_Z*))``,
    ``phi_d = atan(clip(cos theta (U_X sin psi - U_Y cos psi)/U_Z*))``,
    ``U1 = M U_Z*/(cos phi_d cos theta_d)``.

    With the defaults (no floor above 0, no tilt bound) this is the exact inverse of
    :func:`thrust_vector`. With a bound active, the thrust still realises the vertical
    acceleration ``U_Z*`` at ``(theta_d, phi_d)``; the horizontal acceleration is what the bounded
    attitude gives.

    Parameters
    ----------
    U_X, U_Y, U_Z : float
        Desired accelerations [m/s^2].
    psi : float
        Yaw used by the inverse (the measured yaw in the controllers, as in eq. 19).
    mass : float
        Vehicle mass M [kg].
    theta_for_roll : float, optional
        The pitch in eq. (4)'s ``cos theta``. ``None`` (default) uses ``theta_d``, which makes the
        function the exact inverse of :func:`thrust_vector`; the paper's eq. (23) uses the measured pitch.
    min_vertical_accel : float, optional
        Floor on ``U_Z`` [m/s^2]: the thrust can only push "up", so a smaller (or NaN) ``U_Z`` is
        replaced by it. The default 0 leaves ``U_Z`` as is.
    tan_max_tilt : float, optional
        Bound on ``|tan theta_d|`` and ``|tan phi_d|`` (each angle separately), i.e.
        ``tan(max_tilt)`` for ``|theta_d|, |phi_d| <= max_tilt < pi/2``. The tangent is taken, not
        the angle, so the per-sample call does not evaluate ``tan``. Default: unbounded.

    Returns
    -------
    theta_d, phi_d, U1 : float

    Raises
    ------
    ValueError
        If the floored ``U_Z`` is not > 0 (only possible with ``min_vertical_accel <= 0``).
    """
    uz = U_Z if U_Z > min_vertical_accel else min_vertical_accel
    if not uz > 0.0:
        raise ValueError(f"attitude inverse needs U_Z > 0 (thrust upwards), got U_Z={U_Z!r} "
                         f"with min_vertical_accel={min_vertical_accel!r}")
    lim = tan_max_tilt
    cs, ss = math.cos(psi), math.sin(psi)
    # Bounding the tangent bounds the angle (atan is increasing) without a tan per call; an
    # infinite bound leaves the tangent untouched, so the unbounded inverse is the same arithmetic.
    # Conditional expressions, not min/max: this runs every controller sample.
    tan_theta = (U_X * cs + U_Y * ss) / uz
    tan_theta = -lim if tan_theta < -lim else (lim if tan_theta > lim else tan_theta)
    theta_d = math.atan(tan_theta)
    tan_phi = math.cos(theta_d if theta_for_roll is None else theta_for_roll) * (U_X * ss - U_Y * cs) / uz
    tan_phi = -lim if tan_phi < -lim else (lim if tan_phi > lim else tan_phi)
    phi_d = math.atan(tan_phi)
    U1 = mass * uz / (math.cos(phi_d) * math.cos(theta_d))
    return theta_d, phi_d, U1
