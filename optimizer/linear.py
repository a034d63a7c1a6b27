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

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from dynamics.linear import (
    OMEGA_MIN,
    eigenpair_residual,
    exclude_friction,
    rest_jacobian_expr,
    shimmy_abscissa,
)
from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.units import KMH

from .space import DesignSpace

__all__ = ["LinearDesign", "MarginEval", "EigenPair"]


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


class LinearDesign:
    """J(d, v) at x = 0 for one model, base parameter set (with its adhesion) and design space.

    friction: "excluded" (friction parameters set to 0, the margin's definition) or "included".
    """

    def __init__(
        self, model: Model, ps: ParamSet, space: DesignSpace, friction: str = "excluded"
    ) -> None:
        self.model, self.space, self.friction = model, space, friction
        nx, m = model.nx, space.m
        base = model.pvec(ps, 0.0)
        if friction == "excluded":
            base = exclude_friction(model, base)
        self.base = base
        d = ca.SX.sym("d", m)
        v = ca.SX.sym("v")
        parts = [ca.SX(float(b)) for b in base]
        for i, name in enumerate(space.names):
            parts[model.index(name)] = d[i]
        parts[-1] = v
        jd = rest_jacobian_expr(model, ca.vertcat(*parts))
        self.d_sym, self.v_sym, self.J_sym = d, v, jd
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
        dd = np.repeat(designs, k, axis=0).T
        vv = np.tile(speeds, n)[None, :]
        out = np.asarray(self.J.map(n * k)(dd, vv))  # (nx, nx * n * k), column blocks
        self.evaluations += n * k
        return out.reshape(nx, n * k, nx).transpose(1, 0, 2).reshape(n, k, nx, nx)

    def eigenvalues(self, designs: np.ndarray, speeds_ms: np.ndarray) -> np.ndarray:
        """Eigenvalues (1/s), shape (n, k, nx) complex."""
        return np.linalg.eigvals(self.jacobians(designs, speeds_ms))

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
