"""Per-run numbers of the fault benchmark: final altitude error, recovery, crash, time to recover.

Definitions (docs/faults.md):

- ``altitude_mae_final_m``: the mean absolute altitude error |Z - Z_d| over the last
  :data:`FINAL_WINDOW_S` seconds of the run (fdcl-ftc's recovery measure);
- recovered: that MAE is at most :data:`RECOVERY_BAND_M` (fdcl-ftc's 0.5 m) and the run did not crash;
- ``crashed`` (1/0): the run diverged (the simulator stopped it, or its tracking error left the
  campaign's envelope), or the vehicle went below the ground (Z < 0), or it tipped over
  (|theta| or |phi| beyond 90 deg);
- ``time_to_recover_s``: from the fault onset to the first instant from which |Z - Z_d| stays within
  :data:`RECOVERY_BAND_M` to the end of the run; 0 if it never leaves the band after the onset,
  inf if it is outside at the end, empty without a fault or for a crashed run.
"""

from __future__ import annotations

import math

import numpy as np

#: Length [s] of the final window of the altitude MAE.
FINAL_WINDOW_S = 5.0
#: Altitude band [m] of recovery (fdcl-ftc's 0.5 m).
RECOVERY_BAND_M = 0.5
#: The benchmark's columns of a campaign results table.
FAULT_COLUMNS = ("altitude_mae_final_m", "crashed", "time_to_recover_s")


def crash_reason(result) -> str:
    """Why the run counts as crashed (module docstring), or ''."""
    if result.status != "ok":
        return result.message or result.status
    z, theta, phi = result.state[:, 2], result.state[:, 3], result.state[:, 4]
    if np.any(z < 0.0):
        return f"below the ground at t={result.t[np.argmax(z < 0.0)]:.3f} s"
    tipped = (np.abs(theta) > math.pi / 2) | (np.abs(phi) > math.pi / 2)
    if np.any(tipped):
        return f"tipped over (|theta| or |phi| > 90 deg) at t={result.t[np.argmax(tipped)]:.3f} s"
    return ""


def fault_columns(result, onset: float, envelope_exit: str = "") -> dict:
    """The :data:`FAULT_COLUMNS` of a run (``result`` None: a failed run, no values).

    ``envelope_exit``: why the run left the campaign's tracking-error envelope ('' if it did not).
    """
    if result is None or result.t.size == 0:
        return {"altitude_mae_final_m": None, "crashed": None, "time_to_recover_s": None}
    crashed = bool(envelope_exit or crash_reason(result))
    error = np.abs(result.state[:, 2] - result.reference[:, 2])
    final = result.t >= result.t[-1] - FINAL_WINDOW_S - 1e-9
    mae = None if crashed else float(np.mean(error[final]))
    recover = None
    if not crashed and math.isfinite(onset) and onset <= result.t[-1]:
        after = result.t >= onset - 1e-9
        outside = np.flatnonzero(after & (error > RECOVERY_BAND_M))
        if outside.size == 0:
            recover = 0.0
        elif outside[-1] == error.size - 1:
            recover = math.inf
        else:
            recover = float(result.t[outside[-1] + 1] - onset)
    return {"altitude_mae_final_m": mae, "crashed": int(crashed), "time_to_recover_s": recover}
