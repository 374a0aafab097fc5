"""The record of one closed-loop run, shared by the reference simulator, the FMU co-simulation,
the metrics and the plots.

Column conventions (every array's first axis is time):

- ``state``: (N, 12) = positions/angles then their rates, channel order ``CHANNELS``:
  X, Y, Z, theta, phi, psi, X', Y', Z', theta', phi', psi'.
- ``reference``: (N, 6) desired value per channel; theta_d and phi_d are the AISC outputs.
- ``control``: (N, 7) applied inputs, columns ``CONTROL_NAMES``.
- ``effectiveness``, ``disturbance``: (N, 6) rho_i and F_i per channel as applied to the plant.
- ``eso``: (N, 6, 3) the ESO estimates Z1, Z2, Z3 per channel.
- ``total_disturbance``: (N, 6) the true value of what Z3 estimates (the simulator knows it).
- ``rotor_thrust``: (N, 4) applied rotor thrusts, ``rotors`` coupling only (None otherwise).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from quav_ftc.core.vocabulary import CHANNELS


@dataclass
class SimulationResult:
    t: np.ndarray
    state: np.ndarray
    reference: np.ndarray
    control: np.ndarray
    effectiveness: np.ndarray
    disturbance: np.ndarray
    eso: np.ndarray
    total_disturbance: np.ndarray
    #: "ok", or "diverged" when the run stopped early (arrays then end at the last finite sample).
    status: str = "ok"
    message: str = ""
    #: Free-form description: preset, controller, scenario name, sample time, ...
    meta: dict = field(default_factory=dict)
    #: (N, 4) the applied rotor thrusts [N] (``rotors`` coupling only, else None).
    rotor_thrust: np.ndarray | None = None

    def channel_error(self, channel: str) -> np.ndarray:
        """Tracking error ``y - y_d`` of one channel."""
        i = CHANNELS.index(channel)
        return self.state[:, i] - self.reference[:, i]
