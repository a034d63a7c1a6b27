"""Floquet multipliers of a periodic orbit and its sizes (state scales, output amplitudes).

Phase condition of the shooting system: the initial point lies on the hyperplane orthogonal to the
(scaled) flow there. The Floquet multipliers are the eigenvalues of the Poincaré map of that
section, so the trivial multiplier is removed exactly; the eigenvalue of the monodromy closest to 1
is kept as a check.
"""

from __future__ import annotations

import numpy as np

__all__ = ["floquet_multipliers", "orbit_scale", "orbit_amplitude"]


def floquet_multipliers(M: np.ndarray, f0: np.ndarray, scale: np.ndarray | None = None):
    """Non-trivial Floquet multipliers and the trivial one.

    M (nx, nx): monodromy; f0 (nx,): vector field at the orbit point; scale (nx,): state scales.
    The non-trivial multipliers (nx-1,) are the eigenvalues of the Poincaré map of the section
    orthogonal to the (scaled) flow, sorted by decreasing modulus; the trivial one is the
    eigenvalue of M closest to 1 (a check: it should be ≈ 1).
    """
    w = np.ones(M.shape[0]) if scale is None else 1.0 / np.asarray(scale)
    Ms = (w[:, None] * M) / w[None, :]
    n = w * f0
    nrm = np.linalg.norm(n)
    ev_all = np.linalg.eigvals(Ms)
    trivial = complex(ev_all[np.argmin(np.abs(ev_all - 1.0))])
    if not np.isfinite(nrm) or nrm == 0.0:
        return ev_all[np.argsort(-np.abs(ev_all))], trivial
    n = n / nrm
    # orthonormal basis Q of the section n^perp
    q, _ = np.linalg.qr(np.column_stack([n, np.eye(len(n))]))
    Q = q[:, 1:]
    ev = np.linalg.eigvals(Q.T @ Ms @ Q)
    return ev[np.argsort(-np.abs(ev))], trivial


def orbit_scale(X: np.ndarray, rel_floor: float = 1e-3) -> np.ndarray:
    """State scales (nx,) from an orbit record X (k, nx): max |x_i|, floored at rel_floor·max."""
    s = np.max(np.abs(X), axis=0)
    top = float(np.max(s)) if s.size else 1.0
    return np.maximum(s, rel_floor * top if top > 0 else 1.0)


def _peak(y: np.ndarray) -> float:
    """Maximum of a periodic sampled signal with parabolic refinement around the sample peak."""
    i = int(np.argmax(y))
    n = len(y)
    a, b, c = y[(i - 1) % n], y[i], y[(i + 1) % n]
    den = a - 2 * b + c
    if den >= 0:
        return float(b)
    pk = 0.5 * (a - c) / den
    return float(b - 0.25 * (a - c) * pk)


def orbit_amplitude(Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(max |y|, half peak-to-peak), each (ny,), of one period of outputs Y (N+1, ny)."""
    Yc = Y[:-1] if Y.shape[0] > 2 else Y
    ymax = np.array([_peak(Yc[:, j]) for j in range(Yc.shape[1])])
    ymin = -np.array([_peak(-Yc[:, j]) for j in range(Yc.shape[1])])
    return np.maximum(np.abs(ymax), np.abs(ymin)), 0.5 * (ymax - ymin)
