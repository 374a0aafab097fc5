"""Frequency-domain analysis of one channel: the classic linear ADRC designed by bandwidth
parameterisation, and the paper's fixed-time design linearised three ways (linear limit,
describing-function equivalent gains, ``control.linearize`` of the nonlinear channel).

Everything here is built on python-control; the nonlinear observer and law come from
:mod:`quav_ftc.core`.
"""
