"""Attitude inverse solution calculation (AISC), eq. (2)-(4), and the thrust-vector relations it inverts.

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
    U_X: float, U_Y: float, U_Z: float, psi: float, mass: float, theta_for_roll: float | None = None
) -> tuple[float, float, float]:
    """Eq. (3), (4) and (2): desired pitch, roll and the thrust realising ``(U_X, U_Y, U_Z)`` at yaw ``psi``.

    ``theta_d = atan((U_X cos psi + U_Y sin psi)/U_Z)``,
    ``phi_d = atan(cos theta (U_X sin psi - U_Y cos psi)/U_Z)``,
    ``U1 = M U_Z/(cos phi_d cos theta_d)``.

    Parameters
    ----------
    U_X, U_Y, U_Z : float
        Desired accelerations. ``U_Z`` must be > 0 (the thrust can only push "up").
    psi : float
        Yaw used by the inverse (the measured yaw in the controllers, as in eq. 19).
    mass : float
        Vehicle mass M [kg].
    theta_for_roll : float, optional
        The pitch in eq. (4)'s ``cos theta``. ``None`` (default) uses ``theta_d``, which makes the
        function the exact inverse of :func:`thrust_vector`; the paper's eq. (23) uses the measured pitch.

    Returns
    -------
    theta_d, phi_d, U1 : float
    """
    if not U_Z > 0.0:
        raise ValueError(f"attitude inverse needs U_Z > 0 (thrust upwards), got U_Z={U_Z!r}")
    cs, ss = math.cos(psi), math.sin(psi)
    theta_d = math.atan((U_X * cs + U_Y * ss) / U_Z)
    ct = math.cos(theta_d if theta_for_roll is None else theta_for_roll)
    phi_d = math.atan(ct * (U_X * ss - U_Y * cs) / U_Z)
    U1 = mass * U_Z / (math.cos(phi_d) * math.cos(theta_d))
    return theta_d, phi_d, U1
