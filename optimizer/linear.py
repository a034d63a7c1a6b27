"""Friction-excluded linearisation of straight running as a function of (design, speed).

The Jacobian J(d, v) = ∂f/∂x at x = 0, with the friction parameters set to 0 and the design
variables d (SI, (m,)) and the speed v (m/s) left symbolic, comes from the model's single CasADi
definition. It serves three purposes:

* batched numeric spectra for many designs (numpy ``eigvals`` on stacked matrices);
* the eigen-pair equations J w = (σ + iω) w of the IPOPT margin problem (:mod:`.margin_nlp`);
* sensitivities by the implicit-function theorem on those same equations (exact CasADi
  derivatives of the residual; one linear solve per eigen-pair).

Margin convention: the *shimmy modes* are the oscillatory eigenvalues (|Im λ| > OMEGA_MIN); the
margin of a design over a speed grid is −max Re λ over those modes and speeds (1/s). A positive
margin ε means every shimmy mode decays at least like e^(−εt): the friction-excluded Hopf speeds
lie outside the checked speed range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.units import KMH

from .space import DesignSpace

__all__ = ["OMEGA_MIN", "MARGIN_TOL", "LinearDesign", "MarginEval", "EigenPair", "eigpair_residual"]

#: Eigenvalues with |Im λ| below this (rad/s) are not shimmy modes (slip relaxation, drift).
OMEGA_MIN = 0.5
#: Absolute tolerance (1/s) of every margin comparison (IPOPT meets its constraints to ~1e-9).
MARGIN_TOL = 1e-6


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


def eigpair_residual(J, z, cr, ci):
    """Real form of J w = (σ + iω) w and cᴴw = 1 for z = [Re w, Im w, σ, ω] (2nx + 2,).

    J (nx, nx) SX; cr, ci (nx,): real and imaginary part of c, which fixes scale and phase of w
    (c = w0/|w0|² for an initial guess w0); numbers or symbols. Returns the residual (2nx + 2,).
    """
    nx = J.shape[0]
    wr, wi, s, om = z[:nx], z[nx : 2 * nx], z[2 * nx], z[2 * nx + 1]
    cr, ci = ca.vec(cr), ca.vec(ci)
    return ca.vertcat(
        ca.mtimes(J, wr) - s * wr + om * wi,
        ca.mtimes(J, wi) - s * wi - om * wr,
        ca.dot(cr, wr) + ca.dot(ci, wi) - 1.0,
        ca.dot(cr, wi) - ca.dot(ci, wr),
    )


class LinearDesign:
    """J(d, v) at x = 0 for one model, base parameter set (with its adhesion) and design space.

    friction: "excluded" (friction parameters set to 0, the margin's definition) or "included".
    """

    def __init__(
        self, model: Model, ps: ParamSet, space: DesignSpace, friction: str = "excluded"
    ) -> None:
        self.model, self.space, self.friction = model, space, friction
        x, pf, xdot, _ = model.symbols
        nx, m = model.nx, space.m
        base = model.pvec(ps, 0.0)
        if friction == "excluded":
            for name in model.friction_params:
                base[model.index(name)] = 0.0
        self.base = base
        d = ca.SX.sym("d", m)
        v = ca.SX.sym("v")
        parts = [ca.SX(float(b)) for b in base]
        for i, name in enumerate(space.names):
            parts[model.index(name)] = d[i]
        parts[-1] = v
        pexpr = ca.vertcat(*parts)
        jac = ca.substitute(ca.jacobian(xdot, x), x, ca.DM.zeros(nx))
        jd = ca.substitute(jac, pf, pexpr)
        self.d_sym, self.v_sym, self.J_sym = d, v, jd
        self.J = ca.Function("J_dv", [d, v], [jd], ["d", "v"], ["J"])
        z = ca.SX.sym("z", 2 * nx + 2)
        c_r, c_i = ca.SX.sym("cr", nx), ca.SX.sym("ci", nx)
        res = eigpair_residual(jd, z, c_r, c_i)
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
        osc = np.abs(lam.imag) > OMEGA_MIN
        re = np.where(osc, lam.real, -np.inf)
        absc = re.max(axis=2)
        absc = np.where(np.isfinite(absc), absc, -1e3)  # no shimmy mode at all: very stable
        k = np.argmax(absc, axis=1)
        n = absc.shape[0]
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
        :func:`eigpair_residual`): dz/dq = −G_z⁻¹ G_q with exact CasADi Jacobians.
        """
        w = pair.w
        c = np.conj(w) / np.vdot(w, w)
        z = np.concatenate([w.real, w.imag, [pair.sigma, pair.omega]])
        gz, gq = (np.asarray(a) for a in self._ift(z, np.ravel(design), pair.speed, c.real, c.imag))
        dz = -np.linalg.solve(gz, gq)
        row = dz[2 * self.nx]
        return row[:-1].copy(), float(row[-1])
