"""First Lyapunov coefficient of a Hopf point from exact CasADi derivatives.

Conventions (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., sec. 3.5): with
A = f_x(0), A q = iωq, ⟨q, q⟩ = 1, Aᵀp = −iωp, ⟨p, q⟩ = 1 and ⟨a, b⟩ = āᵀb, the state near the
Hopf point is x ≈ z q + z̄ q̄ and ż = (μ(v) + iω) z + c1 z|z|²; the first Lyapunov coefficient is
l1 = Re c1 / ω. Example: the real form (x1, x2) = (Re u, Im u) of u̇ = (λ + iω)u + (α + iβ)|u|²u
has q = (1, −i)/√2, so u = √2 z, c1 = 2(α + iβ) and l1 = 2α/ω; with the other common choice
q = (1, −i)/2 (z = u) it would be α/ω. Only the sign of l1 and the predicted cycle amplitude are
independent of the normalisation.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ParameterError

__all__ = ["first_lyapunov_coefficient"]


@dataclass
class _Forms:
    jac: ca.Function  # (x, p) -> f_x
    b: ca.Function  # (x, p, u, w) -> B(u, w)
    c: ca.Function  # (x, p, u, w, s) -> C(u, w, s)


def forms_of(f: ca.Function) -> _Forms:
    """Jacobian and 2nd/3rd directional-derivative forms of f(x, p) as CasADi Functions."""
    sym = ca.SX if f.is_a("SXFunction") else ca.MX
    x = sym.sym("x", f.size1_in(0))
    p = sym.sym("p", f.size1_in(1))
    u, w, s = (sym.sym(n, f.size1_in(0)) for n in ("u", "w", "s"))
    fx = f(x, p)
    b = ca.jtimes(ca.jtimes(fx, x, u), x, w)
    c = ca.jtimes(b, x, s)
    return _Forms(
        ca.Function("fx", [x, p], [ca.jacobian(fx, x)]),
        ca.Function("B", [x, p, u, w], [b]),
        ca.Function("C", [x, p, u, w, s], [c]),
    )


def _multilinear(fun: ca.Function, x0, p, args: Sequence[np.ndarray]) -> np.ndarray:
    """Evaluate a real symmetric multilinear form at complex arguments (real/imag expansion)."""
    out = np.zeros(len(args[0]), dtype=complex)
    parts = [(a.real, a.imag) for a in args]
    for pick in itertools.product((0, 1), repeat=len(args)):
        if any(pick[k] and not np.any(parts[k][1]) for k in range(len(args))):
            continue
        vec = np.asarray(fun(x0, p, *(parts[k][j] for k, j in enumerate(pick)))).ravel()
        out += (1j ** sum(pick)) * vec
    return out


def eigvecs(a: np.ndarray, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Right and left null vectors of A − iωI (q, p with pᴴ(A − iωI) ≈ 0)."""
    u, _, vh = np.linalg.svd(a - 1j * omega * np.eye(a.shape[0]))
    return vh[-1].conj(), u[:, -1]


def normalise(q: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """⟨q, q⟩ = 1 and ⟨p, q⟩ = 1."""
    q = q / np.linalg.norm(q)
    return q, p / np.conj(np.vdot(p, q))


def lyapunov(
    forms: _Forms, x0, p, a: np.ndarray, omega: float, q: np.ndarray, padj: np.ndarray
) -> tuple[float, float]:
    """(l1, scale): l1 per Kuznetsov (3.20); scale = sum of the term magnitudes / (2ω)."""
    qb = q.conj()
    b = forms.b
    b_qqb = _multilinear(b, x0, p, [q, qb]).real  # real by symmetry
    h11 = np.linalg.solve(a, b_qqb)
    h20 = np.linalg.solve(2j * omega * np.eye(a.shape[0]) - a, _multilinear(b, x0, p, [q, q]))
    terms = (
        np.vdot(padj, _multilinear(forms.c, x0, p, [q, q, qb])),
        -2.0 * np.vdot(padj, _multilinear(b, x0, p, [q, h11.astype(complex)])),
        np.vdot(padj, _multilinear(b, x0, p, [qb, h20])),
    )
    l1 = sum(t.real for t in terms) / (2.0 * omega)
    return float(l1), float(sum(abs(t) for t in terms) / (2.0 * omega))


def first_lyapunov_coefficient(
    f: ca.Function,
    x0: np.ndarray,
    p: np.ndarray,
    omega: float,
    q: np.ndarray | None = None,
    p_adj: np.ndarray | None = None,
) -> float:
    """First Lyapunov coefficient l1 of ẋ = f(x, p) at a Hopf equilibrium x0 (Kuznetsov 3.20).

    f: any differentiable CasADi Function (x, p) -> ẋ (SX or MX). omega > 0: the critical
    frequency (rad/s), A = f_x(x0, p) must have the eigenvalue iω. q, p_adj: right/adjoint
    eigenvectors (optional; computed if omitted); they are renormalised to ⟨q, q⟩ = 1,
    ⟨p, q⟩ = 1. Returns l1 = Re c1 / ω in 1/[x]² (see the module docstring); l1 < 0:
    supercritical. Raises numpy.linalg.LinAlgError if A is singular.
    """
    if not (math.isfinite(omega) and omega > 0):
        raise ParameterError("omega", f"must be finite and > 0 rad/s, got {omega}")
    forms = forms_of(f)
    x0 = np.asarray(x0, dtype=float)
    p = np.asarray(p, dtype=float)
    a = np.asarray(forms.jac(x0, p))
    q0, pa0 = eigvecs(a, omega)
    q = q0 if q is None else np.asarray(q, dtype=complex)
    pa = pa0 if p_adj is None else np.asarray(p_adj, dtype=complex)
    return lyapunov(forms, x0, p, a, omega, *normalise(q, pa))[0]
