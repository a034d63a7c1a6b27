"""The linearisation of straight running as a function of (design, speed), for the optimizer.

J(d, v) = ∂f/∂x at x = 0 with the design variables d (SI, (m,)) and the speed v (m/s) left
symbolic, built on the one linear-stability core (:mod:`dynamics.linear`: the friction
treatment, the Jacobian at x = 0, the eigen-pair equations and the margin's definition). It
serves three purposes:

* batched numeric spectra and margins for many designs (numpy ``eigvals`` on stacked matrices);
* the eigen-pair equations of the IPOPT margin problem (:mod:`.margin_nlp`);
* sensitivities by the implicit-function theorem on those same equations (exact CasADi
  derivatives of the residual; one linear solve per eigen-pair).

The margin is :mod:`dynamics.linear`'s: −max Re λ over the shimmy modes (|Im λ| > OMEGA_MIN) and
the checked speeds, friction excluded (1/s).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from dynamics.cemit import SIMD_DECLS, emit_lane_kernel
from dynamics.csim import compile_source
from dynamics.linear import (
    OMEGA_MIN,
    eigenpair_residual,
    exclude_friction,
    rest_jacobian_expr,
    shimmy_abscissa,
    stacked_eigvals,
)
from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.units import KMH

from .space import DesignSpace

__all__ = ["LinearDesign", "MarginEval", "EigenPair", "design_jacobian"]

_BATCH_C = r"""
void linjac(long n, const double* P, double* J) {
  double pp[NP * L], hp[NH * L + 1], out[NJ * L], xd[L];
  for (long b = 0; b < n; b += L) {
    for (int l = 0; l < L; l++) {
      long c = b + l < n ? b + l : n - 1;
      xd[l] = 0.0;
      for (int j = 0; j < NP; j++) pp[j * L + l] = P[c * NP + j];
    }
    jz_pre(pp, hp);
    jz(xd, hp, out);
    for (int l = 0; l < L && b + l < n; l++)
      for (int i = 0; i < NJ; i++) J[(b + l) * NJ + i] = out[i * L + l];
  }
}
"""
_COMPILED: dict[str, Callable[[np.ndarray], np.ndarray]] = {}


def _compiled_jacobian(model: Model) -> Callable[[np.ndarray], np.ndarray]:
    """P (n, np_full) -> J(x = 0) (n, nx, nx): the model's Jacobian at rest as compiled C (a
    lane kernel of :mod:`dynamics.cemit`, once per model, disk cache) instead of CasADi's
    interpreter; same expression, so the same values up to round-off."""
    if model.name not in _COMPILED:
        tag = "linjac_" + "".join(c if c.isalnum() else "_" for c in model.name)
        pf, nx = model.symbols[1], model.nx
        xd = ca.SX.sym("xd", 1)
        f = ca.Function("jz", [xd, pf], [ca.densify(ca.vec(rest_jacobian_expr(model)))])
        k = emit_lane_kernel(f, "jz", 8)
        head = f"#include <math.h>\n#define L 8\n#define NP {model.np_full}\n"
        head += f"#define NH {k.n_hoisted}\n#define NJ {nx * nx}\n"
        lib = ctypes.CDLL(str(compile_source(head + SIMD_DECLS + k.code + _BATCH_C, tag)))
        dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
        fn = lib.linjac
        fn.argtypes, fn.restype = [ctypes.c_long, dp, dp], None

        def jac(P: np.ndarray, fn=fn, nx=nx) -> np.ndarray:
            P = np.ascontiguousarray(P, dtype=np.float64)
            out = np.empty((P.shape[0], nx, nx))  # column-major J per row: (n, col, row)
            fn(P.shape[0], P, out)
            return out.transpose(0, 2, 1)

        _COMPILED[model.name] = jac
    return _COMPILED[model.name]


@dataclass
class MarginEval:
    """Margins of n designs over a speed grid.

    margin (n,): −max Re λ of the shimmy modes over the speeds (1/s). worst_speed_kmh (n,),
    worst_frequency_hz (n,): where that maximum is attained. abscissa (n, k): per speed.
    """

    margin: np.ndarray
    worst_speed_kmh: np.ndarray
    worst_frequency_hz: np.ndarray
    abscissa: np.ndarray


@dataclass
class EigenPair:
    """One shimmy mode at one speed: λ = sigma + i·omega (1/s), right eigenvector w (nx,)."""

    speed: float
    sigma: float
    omega: float
    w: np.ndarray


def design_jacobian(model: Model, names, base) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(d (m,), v, J (nx, nx)): the Jacobian at x = 0 as SX of the design variables ``names``
    (SI) and the speed v (m/s), every other parameter taken from ``base`` (np_full entries:
    numbers or SX, e.g. symbols that an NLP passes as parameters)."""
    d, v = ca.SX.sym("d", len(names)), ca.SX.sym("v")
    parts = [b if isinstance(b, ca.SX) else ca.SX(float(b)) for b in base]
    for i, name in enumerate(names):
        parts[model.index(name)] = d[i]
    parts[-1] = v
    return d, v, rest_jacobian_expr(model, ca.vertcat(*parts))


class LinearDesign:
    """J(d, v) at x = 0 for one model, base parameter set (with its adhesion) and design space.

    friction: "excluded" (friction parameters set to 0, the margin's definition) or "included".
    """

    def __init__(
        self, model: Model, ps: ParamSet, space: DesignSpace, friction: str = "excluded"
    ) -> None:
        self.model, self.space, self.friction = model, space, friction
        nx = model.nx
        base = model.pvec(ps, 0.0)
        if friction == "excluded":
            base = exclude_friction(model, base)
        self.base = base
        d, v, jd = design_jacobian(model, space.names, base)
        self.d_sym, self.v_sym, self.J_sym = d, v, jd
        self._d_idx = [model.index(name) for name in space.names]
        self._jc = _compiled_jacobian(model)
        self.J = ca.Function("J_dv", [d, v], [jd], ["d", "v"], ["J"])
        z = ca.SX.sym("z", 2 * nx + 2)
        c_r, c_i = ca.SX.sym("cr", nx), ca.SX.sym("ci", nx)
        res = eigenpair_residual(jd, z, c_r, c_i)
        q = ca.vertcat(d, v)
        self._ift = ca.Function(
            "eig_ift", [z, d, v, c_r, c_i], [ca.jacobian(res, z), ca.jacobian(res, q)]
        )
        self.evaluations = 0

    @property
    def nx(self) -> int:
        return self.model.nx

    # ------------------------------------------------------------------ numeric spectra
    def jacobians(self, designs: np.ndarray, speeds_ms: np.ndarray) -> np.ndarray:
        """J at x = 0, shape (n, k, nx, nx), for designs (n, m) SI and speeds (k,) m/s."""
        designs = np.atleast_2d(np.asarray(designs, dtype=float))
        speeds = np.atleast_1d(np.asarray(speeds_ms, dtype=float))
        n, k, nx = designs.shape[0], speeds.size, self.nx
        P = np.repeat(self.base[None, :], n * k, axis=0)
        P[:, self._d_idx] = np.repeat(designs, k, axis=0)
        P[:, -1] = np.tile(speeds, n)
        self.evaluations += n * k
        return self._jc(P).reshape(n, k, nx, nx)

    def eigenvalues(self, designs: np.ndarray, speeds_ms: np.ndarray) -> np.ndarray:
        """Eigenvalues (1/s), shape (n, k, nx) complex."""
        return stacked_eigvals(self.jacobians(designs, speeds_ms))

    def margins(self, designs: np.ndarray, speeds_ms: np.ndarray) -> MarginEval:
        """Margins of designs (n, m) over speeds (k,) m/s; see :class:`MarginEval`."""
        speeds = np.atleast_1d(np.asarray(speeds_ms, dtype=float))
        lam = self.eigenvalues(designs, speeds)
        absc = shimmy_abscissa(lam)  # (n, k)
        k = np.argmax(absc, axis=1)
        n = absc.shape[0]
        re = np.where(np.abs(lam.imag) > OMEGA_MIN, lam.real, -np.inf)
        j = np.argmax(re[np.arange(n), k], axis=1)
        freq = np.abs(lam[np.arange(n), k, j].imag) / (2 * math.pi)
        return MarginEval(-absc[np.arange(n), k], speeds[k] / KMH, freq, absc)

    def shimmy_modes(
        self, design: np.ndarray, speed_ms: float, band: float = math.inf, limit: int = 4
    ) -> list[EigenPair]:
        """Shimmy modes (Im λ > 0 member) at one design and speed, least damped first, within
        ``band`` (1/s) of the least damped one, at most ``limit``."""
        J = self.jacobians(design, np.array([speed_ms]))[0, 0]
        lam, vec = np.linalg.eig(J)
        idx = [i for i in np.argsort(-lam.real) if lam[i].imag > OMEGA_MIN]
        if not idx:
            return []
        top = lam[idx[0]].real
        out = []
        for i in idx:
            if lam[i].real < top - band or len(out) >= limit:
                break
            out.append(
                EigenPair(
                    float(speed_ms),
                    float(lam[i].real),
                    float(lam[i].imag),
                    vec[:, i] / np.linalg.norm(vec[:, i]),
                )
            )
        return out

    # ------------------------------------------------------------------ sensitivities (IFT)
    def eigen_sensitivity(self, design: np.ndarray, pair: EigenPair) -> tuple[np.ndarray, float]:
        """(dσ/dd (m,) per SI unit, dσ/dv (1/s per m/s)) of a simple eigenvalue σ + iω.

        Implicit-function theorem on G(z; d, v) = 0 (the eigen-pair equations of
        :func:`dynamics.linear.eigenpair_residual`): dz/dq = −G_z⁻¹ G_q with exact CasADi Jacobians.
        """
        w = pair.w
        c = np.conj(w) / np.vdot(w, w)
        z = np.concatenate([w.real, w.imag, [pair.sigma, pair.omega]])
        gz, gq = (np.asarray(a) for a in self._ift(z, np.ravel(design), pair.speed, c.real, c.imag))
        dz = -np.linalg.solve(gz, gq)
        row = dz[2 * self.nx]
        return row[:-1].copy(), float(row[-1])
