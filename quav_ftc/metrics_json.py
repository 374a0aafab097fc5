"""Metrics as strict JSON: the one conversion ``metrics.json`` files go through.

JSON has no ``inf`` or ``nan``; a metric that is undefined (``nan``) or unbounded (``inf``, e.g. a
recovery that never happened in :func:`quav_ftc.core.metrics.run_metrics`) is written as ``null``,
which docs/reproduce.md documents as "undefined". (The campaign summary keeps ``inf`` apart as
"never" on purpose; quav_ftc.campaign.summary.)
"""

from __future__ import annotations

import math


def finite_or_none(value):
    """``value`` with every non-finite float, at any depth of dicts and lists, replaced by None.

    Parameters
    ----------
    value : float, dict, list or any JSON value

    Returns
    -------
    The same structure (new dicts and lists), ready for :func:`json.dumps` without ``allow_nan``.
    """
    if isinstance(value, dict):
        return {key: finite_or_none(item) for key, item in value.items()}
    if isinstance(value, list):
        return [finite_or_none(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


__all__ = ["finite_or_none"]
