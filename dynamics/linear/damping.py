"""How much kingpin damping straight running can take and still shimmy (friction excluded).

The smoothed Stribeck law M·μf(θ̇), μf(ω) = μk[1 + (μs/μk − 1)e^(−κ|ω|)] tanh(σr ω), has the
slope μf'(0) = μs·σr at zero rate, so at x = 0 the friction torque linearises to a viscous damper
of M·μs·σr (N·m·s/rad) at every kingpin: the friction-included Jacobian is the friction-excluded
one with each kingpin damping c_l raised by M·μs·σr (exactly; the |ω| of the Stribeck term does
not enter at first order). :func:`critical_added_damping` gives, per speed, the largest damping
c*(v) that can be added to the named kingpin dampers with an unstable shimmy mode left. Hence:

    straight running with friction is unstable at v (a Hopf point exists, and with it the
    small cycle born there)  ⇔  M·μs·σr < c*(v).

Speeds m/s, damping N·m·s/rad.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..model import Model
from ..params import ParamSet
from .core import eigenvalues, shimmy_abscissa

__all__ = ["CriticalDamping", "critical_added_damping"]


@dataclass(frozen=True)
class CriticalDamping:
    """c*(v) per speed: speeds (n,) m/s, c_star (n,) N·m·s/rad (0 where the shimmy modes are
    stable without added damping); the largest value, the speed (m/s) and the frequency (Hz)
    of the mode there; params: the dampers it was added to."""

    speeds: np.ndarray
    c_star: np.ndarray
    c_max: float
    speed_at_max: float
    frequency_hz: float
    params: tuple[str, ...]


def _abscissa(model: Model, ps: ParamSet, params, speeds, c) -> tuple[np.ndarray, np.ndarray]:
    """(shimmy abscissa (n,), frequency (n,) Hz of the leading shimmy mode), c (n,) added."""
    out, freq = np.zeros(len(speeds)), np.zeros(len(speeds))
    for i, (v, ci) in enumerate(zip(speeds, c)):
        q = ps.copy(**{n: ps.values[n] + float(ci) for n in params})
        lam = eigenvalues(model, q, [v], "excluded")
        out[i] = float(shimmy_abscissa(lam)[0])
        osc = lam[0][np.abs(lam[0].imag) > 1e-6]
        freq[i] = abs(osc[np.argmax(osc.real)].imag) / (2 * np.pi) if osc.size else 0.0
    return out, freq


def critical_added_damping(
    model: Model,
    ps: ParamSet,
    speeds_ms: Sequence[float],
    params: Sequence[str],
    c_hi: float = 1e4,
    rtol: float = 1e-6,
) -> CriticalDamping:
    """c*(v) on the speeds (module docstring): bisection on the added damping c ∈ [0, c_hi]
    for the sign of the friction-excluded shimmy abscissa (which falls as c grows), to a
    relative tolerance rtol. Raises :class:`ParameterError` for an unknown damper or when the
    mode is still unstable at c_hi."""
    for n in params:
        if n not in ps.values:
            raise ParameterError(f"params.{n}", "unknown parameter of this model")
    v = np.asarray(speeds_ms, dtype=float)
    a0, _ = _abscissa(model, ps, params, v, np.zeros(v.size))
    top, _ = _abscissa(model, ps, params, v, np.full(v.size, c_hi))
    if np.any(top > 0):
        raise ParameterError("c_hi", f"shimmy mode still unstable with {c_hi:g} added")
    lo, hi = np.zeros(v.size), np.full(v.size, c_hi)
    unstable = a0 > 0
    while np.any(unstable & (hi - lo > rtol * np.maximum(hi, 1.0))):
        mid = 0.5 * (lo + hi)
        a, _ = _abscissa(model, ps, params, v, mid)
        lo, hi = np.where(a > 0, mid, lo), np.where(a > 0, hi, mid)
    c = np.where(unstable, lo, 0.0)
    i = int(np.argmax(c))
    _, f = _abscissa(model, ps, params, v[i : i + 1], c[i : i + 1])
    return CriticalDamping(v, c, float(c[i]), float(v[i]), float(f[0]), tuple(params))
