"""Unit conversions: the one home of the project's units (docs/conventions.md, "Units").

Lengths are metres everywhere inside the package. A quantity in millimetres carries ``_mm`` in its
name (raw Vicon logs, depth PNGs, BOP files) and is converted with :func:`mm_to_m` /
:func:`m_to_mm` at the boundary, never with a bare ``1000``. Durations are seconds unless a name
ends in ``_ms``. This module needs numpy alone, so the workflow's planning code
(:mod:`sixdof.plan`, read on every ``snakemake`` invocation) uses it without loading scipy through
:mod:`sixdof.geometry`, which re-exports these names.
"""
from __future__ import annotations

import numpy as np

MM_PER_M = 1000.0


def mm_to_m(x_mm):
    """Millimetres to metres: :math:`x_m = x_{mm} / 1000`."""
    return np.asarray(x_mm, dtype=np.float64) / MM_PER_M


def m_to_mm(x_m):
    """Metres to millimetres: :math:`x_{mm} = 1000 x_m`."""
    return np.asarray(x_m, dtype=np.float64) * MM_PER_M


def s_to_ms(x_s):
    """Seconds to milliseconds: :math:`x_{ms} = 1000 x_s` (scalars or arrays)."""
    return np.asarray(x_s, dtype=np.float64) * 1000.0


def ms_to_s(x_ms) -> float:
    """Milliseconds to seconds (a scalar duration): :math:`x_s = x_{ms} / 1000`."""
    return float(x_ms) / 1000.0
