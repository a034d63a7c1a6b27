"""Compiled period flow: whole RK4 flows, with or without sensitivities, in one C call each.

A small C driver (below) loops over all N RK4 steps of a flow, so a flow is one call instead of
one call per segment. The vector field is emitted by :mod:`dynamics.cemit` with its parameter-
only part evaluated once per call. For the sensitivities (the variational equations with
respect to the initial state, the step size and up to two parameter directions) every column
is a SIMD lane of one Jacobian-vector kernel f_x s, whose state-only part (the partial
derivatives at the stage point) is evaluated once per stage; f_p D of the parameter columns
comes from a second kernel, only when asked for (``ndir``). The column blocks can be split over
two OpenMP threads (each advances the state by the same code, so both see the same
trajectory). The threads follow the sweep's rule (:func:`dynamics.csim.omp_threads`:
``SHIMMY_THREADS``, else the CPUs; pool workers run single-threaded); ``SHIMMY_FLOW_THREADS``
overrides it for the flows alone. The columns are two equal blocks (:func:`lanes_for`), one per
thread. On the quiet 2-core machine the second thread takes a one-direction sensitivity flow
from 1.8 to 0.9-1.1 ms (22 states, 640 steps); on a loaded machine each call waits
for the slower thread, so there ``SHIMMY_FLOW_THREADS=1`` is the better choice. Compiled once
per model (disk cache, :func:`dynamics.csim.compile_source`).
"""

from __future__ import annotations

import ctypes
import os

import casadi as ca
import numpy as np

from ..cemit import SIMD_DECLS, emit_lane_kernel
from ..csim import compile_source, omp_threads
from ..model import Model

__all__ = ["CompiledFlow", "lanes_for"]

_DRIVER = r"""
#include <stdlib.h>
#include <string.h>
#include <omp.h>

/* One value-only RK4 step of size h from x to xn (fv: the vector field, hf its parameter-only
   values from fv_pre). */
static void rk4_step(const double* x, double h, const double* hf, double* xn) {
  double xa[NX], k1[NX], k2[NX], k3[NX], k4[NX];
  fv(x, hf, k1);
  for (int i = 0; i < NX; i++) xa[i] = x[i] + 0.5 * h * k1[i];
  fv(xa, hf, k2);
  for (int i = 0; i < NX; i++) xa[i] = x[i] + 0.5 * h * k2[i];
  fv(xa, hf, k3);
  for (int i = 0; i < NX; i++) xa[i] = x[i] + h * k3[i];
  fv(xa, hf, k4);
  for (int i = 0; i < NX; i++) xn[i] = x[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

/* xT = phi_{N h}(x0): N value-only RK4 steps. Returns 0, or 1 if the state left the finite
   set. */
int orb_flow(const double* x0, double h, long N, const double* p, double* xT) {
  double hf[NHF + 1], x[NX], xn[NX];
  fv_pre(p, NULL, hf, NULL);
  memcpy(x, x0, sizeof(double) * NX);
  for (long s = 0; s < N; s++) {
    rk4_step(x, h, hf, xn);
    memcpy(x, xn, sizeof(double) * NX);
  }
  memcpy(xT, x, sizeof(double) * NX);
  for (int i = 0; i < NX; i++) if (!(x[i] - x[i] == 0.0)) return 1;
  return 0;
}

/* Trajectory of N steps: X (N+1, NX) and outputs Y (N+1, NY), row 0 at x0. */
int orb_traj(const double* x0, double h, long N, const double* p, double* X, double* Y) {
  double hf[NHF + 1], hy_[NHY + 1];
  fv_pre(p, NULL, hf, NULL);
  hy_pre(p, NULL, hy_, NULL);
  memcpy(X, x0, sizeof(double) * NX);
  hy(X, hy_, Y);
  for (long s = 1; s <= N; s++) {
    rk4_step(X + (s - 1) * NX, h, hf, X + s * NX);
    hy(X + s * NX, hy_, Y + s * NY);
  }
  return 0;
}

/* One RK4 stage of the sensitivities of the blocks b0, b0 + db, ...: k = f(xa) and
   K = f_x Sa (+ f_p D in the ndir parameter columns), the columns of Sa (SD) being the lanes
   of jv; hc, hcd and hcv hold the values of jv, f_p D and f_v that depend on p (and D) only;
   vmode: the first direction is the speed (f_v = df/dv from pdv, the second from pd1). */
static void stage(const double* xa, const double* hc, const double* hcd, const double* hcv,
                  int vmode, double* H, const double* SD, int nb, int ndir, int b0, int db,
                  double* k, double* K) {
  double kp[2 * NX], hd[NHD + 1];
  jv_pre(xa, hc, H, k);
  if (vmode) {  /* first direction = the speed: its own small kernel */
    if (ndir >= 1) pdv_pre(xa, hcv, hd, kp);
    if (ndir == 2) pd1_pre(xa, hcd, hd, kp + NX);
  } else {
    if (ndir == 1) pd1_pre(xa, hcd, hd, kp);
    if (ndir == 2) pd2_pre(xa, hcd, hd, kp);
  }
  for (int b = b0; b < nb; b += db) {
    jv(SD + b * LW, H, K + b * LW);
    for (int j = 0; j < ndir; j++)  /* parameter columns: + f_p D */
      if (NX + 1 + j >= b * LW && NX + 1 + j < (b + 1) * LW)
        for (int i = 0; i < NX; i++) K[i * NCP + NX + 1 + j] += kp[j * NX + i];
  }
}

/* SD rows [0, NX) of the blocks b0, b0 + db, ...: Sx + a K (+ c k in the h column NX). */
static void stage_in(double* SD, const double* Sx, const double* K, const double* k, double a,
                     double c, int nb, int b0, int db) {
  for (int b = b0; b < nb; b += db)
    for (int i = 0; i < NX; i++) {
      for (int q = i * NCP + b * LW; q < i * NCP + (b + 1) * LW; q++)
        SD[q] = K ? Sx[q] + a * K[q] : Sx[q];
      if (K && NX >= b * LW && NX < (b + 1) * LW) SD[i * NCP + NX] += c * k[i];
    }
}

/* State and sensitivities after N steps: xT (NX), S (NX, NC) column-major with columns
   d/dx0 (NX), d/dh, d/dD (2); D (NP, 2) column-major. The columns are the lanes of jv, in
   NB blocks of LW; blocks are split over two threads when nthreads > 1 (each thread also
   advances the state, by the same code, so both see the same trajectory). */
int orb_flow_sens(const double* x0, double h, long N, const double* p, const double* D,
                  int ndir, int vmode, int nthreads, double* xT, double* S) {
  int nb = (NX + 1 + ndir + LW - 1) / LW;
  #pragma omp parallel num_threads(2) if (nthreads > 1)
  {
    int db = omp_get_num_threads(), b0 = omp_get_thread_num();
    double x[NX], xa[NX], pD[3 * NP], hc[NHCJ + 1], hcd[NHC + 1], hcv[NHCV + 1], H[NHJ + 1];
    double k1[NX], k2[NX], k3[NX], k4[NX];
    double* SD = calloc((size_t)NX * NCP, sizeof(double));
    double* Sx = calloc((size_t)NX * NCP, sizeof(double));
    double* K1 = calloc((size_t)NX * NCP * 4, sizeof(double));
    double *K2 = K1 + NX * NCP, *K3 = K2 + NX * NCP, *K4 = K3 + NX * NCP;
    for (int i = 0; i < NX; i++) Sx[i * NCP + i] = 1.0;
    memcpy(pD, p, sizeof(double) * NP);
    memcpy(pD + NP, D + (vmode ? NP : 0), sizeof(double) * (vmode ? 1 : 2) * NP);
    jv_const(p, hc);
    if (vmode) {
      pdv_const(p, hcv);
      if (ndir == 2) pd1_const(pD, hcd);
    } else {
      if (ndir == 1) pd1_const(pD, hcd);
      if (ndir == 2) pd2_const(pD, hcd);
    }
    memcpy(x, x0, sizeof(double) * NX);
    for (long s = 0; s < N; s++) {
      stage_in(SD, Sx, NULL, NULL, 0.0, 0.0, nb, b0, db);
      stage(x, hc, hcd, hcv, vmode, H, SD, nb, ndir, b0, db, k1, K1);
      for (int i = 0; i < NX; i++) xa[i] = x[i] + 0.5 * h * k1[i];
      stage_in(SD, Sx, K1, k1, 0.5 * h, 0.5, nb, b0, db);
      stage(xa, hc, hcd, hcv, vmode, H, SD, nb, ndir, b0, db, k2, K2);
      for (int i = 0; i < NX; i++) xa[i] = x[i] + 0.5 * h * k2[i];
      stage_in(SD, Sx, K2, k2, 0.5 * h, 0.5, nb, b0, db);
      stage(xa, hc, hcd, hcv, vmode, H, SD, nb, ndir, b0, db, k3, K3);
      for (int i = 0; i < NX; i++) xa[i] = x[i] + h * k3[i];
      stage_in(SD, Sx, K3, k3, h, 1.0, nb, b0, db);
      stage(xa, hc, hcd, hcv, vmode, H, SD, nb, ndir, b0, db, k4, K4);
      for (int b = b0; b < nb; b += db)
        for (int i = 0; i < NX; i++) {
          for (int q = i * NCP + b * LW; q < i * NCP + (b + 1) * LW; q++)
            Sx[q] = Sx[q] + h / 6 * (K1[q] + 2 * K2[q] + 2 * K3[q] + K4[q]);
          if (NX >= b * LW && NX < (b + 1) * LW)
            Sx[i * NCP + NX] += (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) / 6;
        }
      for (int i = 0; i < NX; i++) x[i] = x[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    for (int b = b0; b < nb; b += db)
      for (int c = b * LW; c < (b + 1) * LW && c < NX + 1 + ndir; c++)
        for (int i = 0; i < NX; i++) S[(long)c * NX + i] = Sx[i * NCP + c];
    if (b0 == 0) memcpy(xT, x, sizeof(double) * NX);
    free(SD); free(Sx); free(K1);
  }
  return 0;
}
"""


def lanes_for(nx: int) -> int:
    """Sensitivity columns per SIMD block (lanes of the Jacobian-vector kernel) for nx states:
    half of the nx + 3 columns, rounded up, so that a flow with one parameter direction
    (nx + 2 columns) and one with two (nx + 3) are both two equal blocks, one per thread
    (fixed 8-lane blocks gave 22 states 16 lanes on one thread and 8 on the other)."""
    return -(-(int(nx) + 3) // 2)


def _source(model: Model, tag: str) -> tuple[str, int]:
    """C source of the flows of a model and its number of sensitivity columns."""
    x, pf, xdot, y = model.symbols
    nx, npf = model.nx, model.np_full
    nc = nx + 3  # columns: x0 (nx), step size h, two parameter directions
    lanes = lanes_for(nx)
    nb = -(-nc // lanes)
    nhc = nhd = 0
    s = ca.SX.sym("s", nx)
    jv = ca.Function("jv", [s, x, pf], [ca.densify(ca.jtimes(xdot, x, s)), ca.densify(xdot)])
    kj = emit_lane_kernel(jv, "jv", lanes, ld="NCP", shared_p=True)
    code = kj.code
    one = ca.SX.sym("u")
    kv = emit_lane_kernel(
        ca.Function("pdv", [one, x, pf], [one, ca.densify(ca.jacobian(xdot, pf[npf - 1]))]),
        "pdv",
        1,
        "1",
        True,
    )
    code += kv.code
    for nd in (1, 2):  # f_p D for the first nd parameter directions (no lane part)
        Dm = ca.SX.sym("D", npf, nd)
        fpd = ca.Function(
            f"pd{nd}",
            [one, x, ca.vertcat(pf, ca.vec(Dm))],
            [one, ca.densify(ca.vec(ca.jtimes(xdot, pf, Dm)))],
        )
        kd = emit_lane_kernel(fpd, f"pd{nd}", 1, "1", True)
        code += kd.code
        nhc = max(nhc, kd.n_const) if nd > 1 else kd.n_const
        nhd = max(nhd, kd.n_hoisted, kv.n_hoisted)
    kf = emit_lane_kernel(ca.Function("fv", [x, pf], [ca.densify(xdot)]), "fv", 1, "1", True)
    ky = emit_lane_kernel(ca.Function("hy", [x, pf], [ca.densify(y)]), "hy", 1, "1", True)
    head = (
        f"#include <math.h>\n/* {tag} */\n#define NX {nx}\n#define NP {npf}\n"
        f"#define NY {model.ny}\n#define NC {nc}\n#define LW {lanes}\n#define NB {nb}\n"
        f"#define NCP {nb * lanes}\n#define NHJ {kj.n_hoisted}\n#define NHF {kf.n_hoisted}\n"
        f"#define NHY {ky.n_hoisted}\n#define NHC {nhc}\n#define NHD {nhd}\n"
        f"#define NHCJ {kj.n_const}\n#define NHCV {kv.n_const}\n"
    )
    return head + SIMD_DECLS + code + kf.code + ky.code + _DRIVER, nc


class CompiledFlow:
    """ctypes handle on a model's compiled flows (see the module docstring).

    States SI (nx,); p the full parameter vector (np_full,); h the RK4 step (s); N steps.
    """

    def __init__(self, model: Model, tag: str) -> None:
        self.nx, self.ny = model.nx, model.ny
        source, self.nc = _source(model, tag)
        lib = ctypes.CDLL(str(compile_source(source, tag, openmp=True)))
        dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
        d, lg = ctypes.c_double, ctypes.c_long
        self._flow = lib.orb_flow
        self._flow.argtypes = [dp, d, lg, dp, dp]
        self._traj = lib.orb_traj
        self._traj.argtypes = [dp, d, lg, dp, dp, dp]
        self._sens = lib.orb_flow_sens
        self._sens.argtypes = [dp, d, lg, dp, dp, ctypes.c_int, ctypes.c_int, ctypes.c_int, dp, dp]
        self._ev = np.zeros(model.np_full)
        self._ev[-1] = 1.0  # the speed direction
        for fn in (self._flow, self._traj, self._sens):
            fn.restype = ctypes.c_int

    @staticmethod
    def _vec(a) -> np.ndarray:
        return np.ascontiguousarray(a, dtype=np.float64).ravel()

    def flow(self, x0: np.ndarray, h: float, N: int, p: np.ndarray) -> np.ndarray:
        """State after N steps of size h, shape (nx,) (may be non-finite)."""
        out = np.empty(self.nx)
        self._flow(self._vec(x0), float(h), int(N), self._vec(p), out)
        return out

    def trajectory(self, x0: np.ndarray, h: float, N: int, p: np.ndarray):
        """States X (N+1, nx) and outputs Y (N+1, ny), row 0 at x0."""
        X = np.empty((N + 1, self.nx))
        Y = np.empty((N + 1, self.ny))
        self._traj(self._vec(x0), float(h), int(N), self._vec(p), X, Y)
        return X, Y

    def flow_sens(
        self, x0: np.ndarray, h: float, N: int, p: np.ndarray, D: np.ndarray, ndir: int = 2
    ):
        """(xT (nx,), S (nx, nx+3)): columns d xT / d(x0, h, D[:, 0], D[:, 1]); only the first
        ndir (0-2) parameter columns are computed, the others are zero."""
        xT = np.empty(self.nx)
        S = np.zeros((self.nc, self.nx))  # column-major (nx, nc) = row-major (nc, nx)
        Dc = np.ascontiguousarray(np.asarray(D, dtype=np.float64).T)  # (2, np) = col-major D
        nt = omp_threads(int(os.environ.get("SHIMMY_FLOW_THREADS", "0")) or None)
        vmode = int(np.array_equal(Dc[0], self._ev))
        self._sens(self._vec(x0), float(h), int(N), self._vec(p), Dc, int(ndir), vmode, nt, xT, S)
        return xT, S.T
