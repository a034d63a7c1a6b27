"""Distance of a design to a critical manifold in the scaled uncertain space (normal-vector method).

For a design d the critical manifold is the set of uncertain-parameter values α where a
coexistence interval is born inside the operating speed range: tips of fold-of-cycles curves
(:class:`dynamics.continuation.tips.TipSystem`) or folds at a speed edge
(:class:`~dynamics.continuation.tips.EdgeSystem`). With the box's scaled coordinates
s = (α − c)/h, the closest critical point is the minimum-distance NLP

    min ||s(α)||²   subject to   C(y) = 0        (y = (W x0, T, [v,] α), C the augmented system)

solved by IPOPT through CasADi. C is a CasADi function (a ``Callback`` over the compiled period
map) with its Jacobian: the shooting rows and columns are exact sensitivities of the RK4 map,
the test-function rows directional differences (see :mod:`dynamics.continuation.tips`); the
Hessian of the Lagrangian is IPOPT's limited-memory approximation (the objective's own Hessian
is exact but the constraints' are not available). The result is polished by Newton onto the
manifold; its normal n (towards coexistence) gives the signed distance
l = sign(n_s · s*) ||s*|| (positive: the nominal point s = 0 lies on the safe side) and, by the
first-order shift of the manifold uᵀ(G_α δα + G_d δd) = 0, the design gradient
dl/dd = −σ G_dᵀ u / ||n_s||.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import casadi as ca
import numpy as np

from dynamics.continuation.critical import edge_point, tip_point
from dynamics.continuation.settings import DEFAULT, ContinuationSettings
from dynamics.continuation.special import TIP, SpecialPoint
from dynamics.continuation.tips import EdgeSystem, TipSystem, fold_system, newton
from dynamics.model import Model
from dynamics.params import ParamSet

from .uncertainty import UncertainBox

__all__ = [
    "critical_system",
    "solve_closest",
    "project",
    "design_gradient",
    "NLP_MAX_ITER",
]

#: IPOPT iterations per round of the minimum-distance NLP.
NLP_MAX_ITER = 60
#: Rounds (phase section and borders re-set at the last solution between rounds).
NLP_ROUNDS = 3
#: A round that moves the closest point less than this (scaled units) ends the rounds.
NLP_MOVE_TOL = 1e-6


class _Jacobian(ca.Callback):
    """dC/dy of a numpy system as a CasADi function (inputs y and the nominal output)."""

    def __init__(self, name: str, sys_, opts: dict) -> None:
        ca.Callback.__init__(self)
        self.sys_ = sys_
        self.construct(name, opts)

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.sys_.nz if i == 0 else self.sys_.neq, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.sys_.neq, self.sys_.nz)

    def eval(self, arg):
        out = self.sys_.jacobian(np.asarray(arg[0], float).ravel())
        J = np.full((self.sys_.neq, self.sys_.nz), np.nan) if out is None else out[1]
        return [ca.DM(J)]


class _Residual(ca.Callback):
    """C(y) of a numpy system (tip or edge) as a CasADi function with a Jacobian. A failed
    period map gives NaN, which IPOPT's line search treats as an evaluation error."""

    def __init__(self, name: str, sys_, opts: dict | None = None) -> None:
        ca.Callback.__init__(self)
        self.sys_ = sys_
        self._jac: _Jacobian | None = None
        self.construct(name, opts or {})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.sys_.nz, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.sys_.neq, 1)

    def eval(self, arg):
        r = self.sys_.residual(np.asarray(arg[0], float).ravel())
        return [ca.DM(np.full(self.sys_.neq, np.nan) if r is None else r)]

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jac = _Jacobian(name, self.sys_, opts)
        return self._jac


def _ipopt(sys_, y0: np.ndarray, ia: slice, box: UncertainBox, lbx, ubx):
    """One IPOPT solve of min ||(α − c)/h||² s.t. C(y) = 0 from y0."""
    fn = _Residual("critical", sys_)
    y = ca.MX.sym("y", sys_.nz)
    s = (y[ia] - ca.DM(box.centre)) / ca.DM(box.half)
    nlp = {"x": y, "f": ca.sumsqr(s), "g": fn(y)}
    opts = {
        "ipopt.print_level": 0,
        "print_time": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": NLP_MAX_ITER,
        "ipopt.tol": 1e-10,
        "ipopt.acceptable_tol": 1e-7,
        "ipopt.constr_viol_tol": 1e-9,
        "ipopt.hessian_approximation": "limited-memory",
    }
    solver = ca.nlpsol("closest", "ipopt", nlp, opts)
    sol = solver(x0=np.clip(y0, lbx, ubx), lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
    st = solver.stats()
    return (
        np.asarray(sol["x"], float).ravel(),
        str(st.get("return_status", "unknown")),
        int(st.get("iter_count", 0)),
    )


def _bounds(model: Model, sys_, box: UncertainBox, y0, ia: slice, speeds) -> tuple:
    nx = model.nx
    lbx, ubx = np.full(sys_.nz, -np.inf), np.full(sys_.nz, np.inf)
    lbx[nx], ubx[nx] = 0.2 * y0[nx], 5.0 * y0[nx]
    if isinstance(sys_, TipSystem):
        lbx[nx + 1], ubx[nx + 1] = speeds
    specs = {s.name: s for s in model.params}
    lbx[ia] = [max(specs[n].lo for n in p.names) for p in box.params]
    ubx[ia] = [min(specs[n].hi for n in p.names) for p in box.params]
    return lbx, ubx


def critical_system(
    model: Model,
    ps: ParamSet,
    box: UncertainBox,
    kind: str,
    start,
    scale: np.ndarray,
    settings: ContinuationSettings,
):
    """(system, y, α slice) of kind "tip" or "edge" (at the start's speed) through a start
    (x0, period_s, speed, alpha); (None, None, None) where the Jacobian fails."""
    nx = model.nx
    groups = [p.group for p in box.params]
    fs, z = fold_system(
        model, ps, groups, start.x0, start.period_s, start.speed, start.alpha, scale, settings
    )
    if fs is None:
        return None, None, None
    if kind == TIP:
        sys_ = TipSystem.at(fs, z, settings)
        return sys_, z, slice(nx + 2, nx + 2 + box.dim)
    sys_ = EdgeSystem(fs, start.speed)
    return sys_, sys_.reduce(z), slice(nx + 1, nx + 1 + box.dim)


def _col_scale(sys_, ia: slice, box: UncertainBox) -> np.ndarray:
    col = np.ones(sys_.nz)
    col[ia] = box.half
    return col


def project(
    model: Model,
    ps: ParamSet,
    box: UncertainBox,
    kind: str,
    start,
    scale: np.ndarray,
    settings: ContinuationSettings = DEFAULT,
) -> tuple[np.ndarray, float, float, np.ndarray] | None:
    """A point of the design's manifold near a start (least-norm Newton in the box's scaled
    units): (x0 (nx,), period s, speed m/s, alpha (n,) SI) or None."""
    sys_, y, ia = critical_system(model, ps, box, kind, start, scale, settings)
    if sys_ is None:
        return None
    sys_.reanchor(y)
    y_on, _, _ = newton(sys_, y, settings=settings, col_scale=_col_scale(sys_, ia, box))
    if y_on is None:
        return None
    nx = model.nx
    v = float(y_on[nx + 1]) if kind == TIP else start.speed
    return sys_.cyc.x0(sys_.full(y_on) if kind != TIP else y_on), float(y_on[nx]), v, y_on[ia]


def solve_closest(
    model: Model,
    ps: ParamSet,
    box: UncertainBox,
    kind: str,
    start: SpecialPoint,
    scale: np.ndarray,
    speeds: tuple[float, float],
    settings: ContinuationSettings = DEFAULT,
) -> SpecialPoint | None:
    """Closest critical point of the design in ps (its uncertain parameters are the unknowns)
    from a start point (a critical point of this or a nearby design): the tip system
    (kind "tip") or the edge system at the start's speed (kind "edge"); speeds (m/s): the
    operating range. The result is the critical point with its scaled position ``s``, signed
    distance, IPOPT's status and iterations, the KKT angle and ``scale``. None where the
    systems fail (no manifold reached from this start)."""
    sys_, y, ia = critical_system(model, ps, box, kind, start, scale, settings)
    if sys_ is None:
        return None
    col = _col_scale(sys_, ia, box)
    status, iters = "not run", 0
    for _ in range(NLP_ROUNDS):
        sys_.reanchor(y)
        sys_.remesh(y)
        y_on, _, _ = newton(sys_, y, settings=settings, col_scale=col)
        if y_on is None:
            return None
        lbx, ubx = _bounds(model, sys_, box, y_on, ia, speeds)
        y_new, status, it = _ipopt(sys_, y_on, ia, box, lbx, ubx)
        iters += it
        if not np.all(np.isfinite(y_new)):
            return None
        moved = float(np.max(np.abs(box.to_scaled(y_new[ia]) - box.to_scaled(y[ia]))))
        y = y_new
        if moved < NLP_MOVE_TOL:
            break
    sys_.reanchor(y)
    y_on, _, rn = newton(sys_, y, settings=settings, col_scale=col)
    if y_on is None:
        return None
    if kind == TIP:
        cp = tip_point(sys_, y_on, box.labels, settings)
    else:
        cp = edge_point(sys_, y_on, box.labels, start.speed <= speeds[0], settings)
    if cp is None:
        return None
    return _closest(box, cp, status, iters, scale)


def _closest(
    box: UncertainBox, cp: SpecialPoint, status: str, iters: int, scale: np.ndarray
) -> SpecialPoint:
    """The critical point cp with what makes it the design's closest point (module
    docstring: s, the signed distance l, the normal in scaled coordinates)."""
    s = box.to_scaled(cp.alpha)
    ns = box.half * cp.normal
    nrm = float(np.linalg.norm(ns))
    ns = ns / nrm if nrm > 0 else ns
    r = float(np.linalg.norm(s))
    if cp.side_known:
        dist = math.copysign(r, float(ns @ s)) if r > 0 else 0.0
    else:
        dist = r
    cosang = abs(float(ns @ s)) / r if r > 0 and nrm > 0 else 1.0
    angle = math.degrees(math.acos(min(1.0, cosang)))
    return dataclasses.replace(
        cp,
        s=s,
        normal_scaled=ns,
        distance=dist,
        nlp_status=status,
        iterations=iters,
        kkt_angle_deg=angle,
        scale=scale,
    )


def design_gradient(
    model: Model,
    ps: ParamSet,
    box: UncertainBox,
    design_names: Sequence[str],
    design: np.ndarray,
    cp: SpecialPoint,
    settings: ContinuationSettings = DEFAULT,
) -> np.ndarray | None:
    """dl/dd (m,) per SI unit of each design variable at the closest point cp: the manifold's
    first-order shift along its normal, −σ G_dᵀ u / ||n_s|| (u: left null vector of the z-part
    of G's Jacobian; σ aligns n_s = h · G_αᵀ u with the coexistence side). None on failure."""
    nx, k = model.nx, box.dim
    groups = [p.group for p in box.params] + list(design_names)
    vals = list(cp.alpha) + [float(v) for v in design]
    fs, z = fold_system(model, ps, groups, cp.x0, cp.period_s, cp.speed, vals, cp.scale, settings)
    out = fs.jacobian(z) if fs is not None else None
    if out is None:
        return None
    GY = out[1]
    nzp = nx + 2 if cp.kind == TIP else nx + 1
    u = np.linalg.svd(GY[:, :nzp])[0][:, -1]
    Ga, Gd = GY[:, nx + 2 : nx + 2 + k], GY[:, nx + 2 + k :]
    ns = box.half * (Ga.T @ u)
    nrm = float(np.linalg.norm(ns))
    if not (nrm > 0 and math.isfinite(nrm)):
        return None
    sigma = math.copysign(1.0, float(ns @ cp.normal_scaled))
    return -sigma * (Gd.T @ u) / nrm
