"""Generated-C ensemble integrator.

The model's CasADi right-hand side and output functions are emitted as C by CasADi's code
generator; a small hand-written driver (below) integrates many cases at once with classical RK4,
in parallel over cases with OpenMP. The shared library is compiled once per model definition and
cached on disk (key: hash of the generated source and compiler flags), so neither a CLI call nor a
worker process recompiles it. On a cold node the first process compiles under an exclusive file
lock (``KEY.lock`` beside the library) while the others wait for it and then load the same file;
every compilation appends a line to ``build.log`` in the cache folder.
"""

from __future__ import annotations

import ctypes
import fcntl
import hashlib
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from .errors import CompileError

__all__ = [
    "CLibrary",
    "load_library",
    "cache_dir",
    "compile_external",
    "model_source",
    "source_hash",
    "LOCK_TIMEOUT_S",
    "BUILD_LOG",
]

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_BOUND = 2
STATUS_TIMEOUT = 3

DRIVER = r"""
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <omp.h>

#define NX SHM_NX
#define NP SHM_NP
#define NY SHM_NY

static int shm_eval(int (*fn)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int),
                    const double* x, const double* p, double* out,
                    const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w) {
  arg[0] = x; arg[1] = p; res[0] = out;
  return fn(arg, res, iw, w, 0);
}

/* Integrate ncases independent cases for nsteps RK4 steps of size dt.
   x0 (ncases, NX), p (ncases, NP) -> xf (ncases, NX); per-window extrema of the outputs
   ymax, ymin (ncases, nsteps / win_steps, NY); status (ncases): 0 ok, 1 non-finite state,
   2 state bound exceeded, 3 wall-time cap; fail_step (ncases). Optional rec (ncases, nrec, NX)
   stores the state every rec_every steps (rec may be NULL). */
int shimmy_ensemble(int ncases, const double* x0, const double* p, double dt, long nsteps,
                    long win_steps, const double* xbound, double max_seconds, int nthreads,
                    double* xf, double* ymax, double* ymin, int* status, long* fail_step,
                    long rec_every, double* rec) {
  long nwin = nsteps / win_steps;
  long nrec = rec_every > 0 ? nsteps / rec_every : 0;
  casadi_int a1, r1, i1, w1, a2, r2, i2, w2;
  SHM_F_work(&a1, &r1, &i1, &w1);
  SHM_H_work(&a2, &r2, &i2, &w2);
  casadi_int sz_arg = a1 > a2 ? a1 : a2, sz_res = r1 > r2 ? r1 : r2;
  casadi_int sz_iw = i1 > i2 ? i1 : i2, sz_w = w1 > w2 ? w1 : w2;
  if (nthreads > 0) omp_set_num_threads(nthreads);
  #pragma omp parallel
  {
    const casadi_real** arg = malloc(sizeof(casadi_real*) * (sz_arg + 2));
    casadi_real** res = malloc(sizeof(casadi_real*) * (sz_res + 1));
    casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw + 1));
    casadi_real* w = malloc(sizeof(casadi_real) * (sz_w + 1));
    double x[NX], xt[NX], k1[NX], k2[NX], k3[NX], k4[NX], y[NY];
    #pragma omp for schedule(dynamic, 1)
    for (int c = 0; c < ncases; c++) {
      const double* pc = p + (long)c * NP;
      double* cmax = ymax + (long)c * nwin * NY;
      double* cmin = ymin + (long)c * nwin * NY;
      for (long k = 0; k < nwin * NY; k++) { cmax[k] = -INFINITY; cmin[k] = INFINITY; }
      memcpy(x, x0 + (long)c * NX, sizeof(double) * NX);
      int st = 0; long fs = -1;
      double tstart = omp_get_wtime();
      for (long s = 0; s < nsteps; s++) {
        shm_eval(SHM_F, x, pc, k1, arg, res, iw, w);
        for (int i = 0; i < NX; i++) xt[i] = x[i] + 0.5 * dt * k1[i];
        shm_eval(SHM_F, xt, pc, k2, arg, res, iw, w);
        for (int i = 0; i < NX; i++) xt[i] = x[i] + 0.5 * dt * k2[i];
        shm_eval(SHM_F, xt, pc, k3, arg, res, iw, w);
        for (int i = 0; i < NX; i++) xt[i] = x[i] + dt * k3[i];
        shm_eval(SHM_F, xt, pc, k4, arg, res, iw, w);
        int bad = 0;
        for (int i = 0; i < NX; i++) {
          double xn = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
          if (!isfinite(xn)) bad = 1;
          else if (fabs(xn) > xbound[i] && bad == 0) bad = 2;
          xt[i] = xn;
        }
        if (bad) { st = bad; fs = s; break; }
        memcpy(x, xt, sizeof(double) * NX);
        shm_eval(SHM_H, x, pc, y, arg, res, iw, w);
        long wi = s / win_steps;
        if (wi < nwin) {
          for (int j = 0; j < NY; j++) {
            if (y[j] > cmax[wi * NY + j]) cmax[wi * NY + j] = y[j];
            if (y[j] < cmin[wi * NY + j]) cmin[wi * NY + j] = y[j];
          }
        }
        if (rec && (s + 1) % rec_every == 0) {
          long ri = (s + 1) / rec_every - 1;
          if (ri < nrec) memcpy(rec + ((long)c * nrec + ri) * NX, x, sizeof(double) * NX);
        }
        if (max_seconds > 0 && (s & 1023) == 0 && omp_get_wtime() - tstart > max_seconds) {
          st = 3; fs = s; break;
        }
      }
      memcpy(xf + (long)c * NX, x, sizeof(double) * NX);
      status[c] = st; fail_step[c] = fs;
    }
    free(arg); free(res); free(iw); free(w);
  }
  return 0;
}
"""

CFLAGS = ["-O3", "-march=native", "-fno-math-errno", "-fopenmp", "-shared", "-fPIC"]

#: Longest wait (s) for another process's compilation of the same library before giving up.
LOCK_TIMEOUT_S = 600.0
#: File in the cache folder with one line per compilation (time, host, pid, library, seconds).
BUILD_LOG = "build.log"


def cache_dir() -> Path:
    """Directory of compiled model libraries (``SHIMMY_CACHE_DIR`` or ``~/.cache/shimmy``)."""
    d = Path(os.environ.get("SHIMMY_CACHE_DIR", Path.home() / ".cache" / "shimmy"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def generate_source(model, tag: str) -> str:
    """C source: CasADi-generated right-hand side f and outputs h plus the RK4 driver."""
    x, pf, xdot, y = model.symbols
    fname, hname = f"shm_{tag}_f", f"shm_{tag}_h"
    cg = ca.CodeGenerator(f"{tag}.c", {"with_header": False})
    cg.add(ca.Function(fname, [x, pf], [ca.densify(xdot)]))
    cg.add(ca.Function(hname, [x, pf], [ca.densify(y)]))
    drv = (
        DRIVER.replace("SHM_NX", str(model.nx))
        .replace("SHM_NP", str(model.np_full))
        .replace("SHM_NY", str(model.ny))
        .replace("SHM_F_work", f"{fname}_work")
        .replace("SHM_H_work", f"{hname}_work")
        .replace("SHM_F", fname)
        .replace("SHM_H", hname)
    )
    return cg.dump() + drv


class CLibrary:
    """ctypes handle on a compiled model library."""

    def __init__(self, path: Path, nx: int, np_: int, ny: int) -> None:
        self.path, self.nx, self.np, self.ny = path, nx, np_, ny
        self._lib = ctypes.CDLL(str(path))
        fn = self._lib.shimmy_ensemble
        dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
        ip = np.ctypeslib.ndpointer(dtype=np.int32, flags="C_CONTIGUOUS")
        lp = np.ctypeslib.ndpointer(dtype=np.int64, flags="C_CONTIGUOUS")
        fn.argtypes = [
            ctypes.c_int,
            dp,
            dp,
            ctypes.c_double,
            ctypes.c_long,
            ctypes.c_long,
            dp,
            ctypes.c_double,
            ctypes.c_int,
            dp,
            dp,
            dp,
            ip,
            lp,
            ctypes.c_long,
            ctypes.c_void_p,
        ]
        fn.restype = ctypes.c_int
        self._fn = fn

    def run(self, x0, p, dt, nsteps, win_steps, xbound, max_seconds=0.0, nthreads=0, rec_every=0):
        """Integrate; returns (xf, ymax, ymin, status, fail_step, rec or None)."""
        x0 = np.ascontiguousarray(x0, dtype=np.float64)
        p = np.ascontiguousarray(p, dtype=np.float64)
        n = x0.shape[0]
        if x0.shape != (n, self.nx) or p.shape != (n, self.np):
            raise ValueError(
                f"x0 {x0.shape} / p {p.shape} do not match ({n},{self.nx})/({n},{self.np})"
            )
        nwin = nsteps // win_steps
        xf = np.empty((n, self.nx))
        ymax = np.empty((n, nwin, self.ny))
        ymin = np.empty((n, nwin, self.ny))
        status = np.zeros(n, dtype=np.int32)
        fail = np.zeros(n, dtype=np.int64)
        rec = None
        rec_ptr = None
        if rec_every > 0:
            rec = np.zeros((n, nsteps // rec_every, self.nx))
            rec_ptr = rec.ctypes.data
        xb = np.ascontiguousarray(xbound, dtype=np.float64)
        self._fn(
            n,
            x0,
            p,
            float(dt),
            int(nsteps),
            int(win_steps),
            xb,
            float(max_seconds),
            int(nthreads),
            xf,
            ymax,
            ymin,
            status,
            fail,
            int(rec_every),
            rec_ptr,
        )
        return xf, ymax, ymin, status, fail, rec


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if not cc:
        raise CompileError("no C compiler found (install gcc); the simulator needs one")
    return cc


@contextmanager
def _file_lock(path: Path, timeout: float | None = None) -> Iterator[None]:
    """Hold an exclusive advisory lock (``flock``) on ``path`` (waiting ``timeout`` s at most,
    default :data:`LOCK_TIMEOUT_S`); the kernel releases it when the holder exits or dies, so a
    killed compiler never leaves the others waiting."""
    timeout = LOCK_TIMEOUT_S if timeout is None else timeout
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise CompileError(
                        f"waited {timeout:g} s for another process compiling {path.stem}"
                    ) from None
                time.sleep(0.05)
        yield
    finally:
        os.close(fd)


def _build(cc: str, flags: tuple[str, ...], source: str, tag: str, out: Path) -> None:
    """Compile ``source`` into ``out`` (atomic rename) and log it in the cache's build log."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=out.parent) as tmp:
        src = Path(tmp) / f"{tag}.c"
        src.write_text(source)
        tmp_so = Path(tmp) / f"{tag}.so"
        proc = subprocess.run(
            [cc, *flags, "-o", str(tmp_so), str(src), "-lm"], capture_output=True, text=True
        )
        if proc.returncode != 0:
            raise CompileError(f"compiling {tag} failed:\n{proc.stderr[-2000:]}")
        os.replace(tmp_so, out)
    line = (
        f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {socket.gethostname()} pid {os.getpid()}: "
        f"compiled {out.name} in {time.perf_counter() - t0:.2f} s\n"
    )
    with open(out.parent / BUILD_LOG, "a") as fh:
        fh.write(line)


@cache
def _compile(source: str, tag: str, flags: tuple[str, ...] = tuple(CFLAGS)) -> Path:
    cc = _compiler()
    key = hashlib.sha256((source + " ".join(flags) + cc + sys.platform).encode()).hexdigest()[:20]
    out = cache_dir() / f"{tag}-{key}.so"
    if out.exists():
        return out
    with _file_lock(out.with_suffix(".lock")):
        if not out.exists():  # else another process compiled it while this one waited
            _build(cc, flags, source, tag, out)
    return out


_LIBS: dict[str, CLibrary] = {}
_SOURCES: dict[str, str] = {}


def model_source(model) -> str:
    """Generated C source of a model's simulator (generated once per process)."""
    if model.name not in _SOURCES:
        _SOURCES[model.name] = generate_source(model, model.name)
    return _SOURCES[model.name]


def source_hash(model) -> str:
    """Fingerprint of a model's equations: SHA-256 (16 hex digits) of its generated C source.
    Two processes with the same fingerprint integrate the same equations."""
    return hashlib.sha256(model_source(model).encode()).hexdigest()[:16]


def load_library(model) -> CLibrary:
    """Compiled library of a :class:`~dynamics.model.Model` (compiled once, cached on disk)."""
    if model.name not in _LIBS:
        path = _compile(model_source(model), model.name)
        _LIBS[model.name] = CLibrary(path, model.nx, model.np_full, model.ny)
    return _LIBS[model.name]


def compile_external(functions: list[ca.Function], tag: str) -> dict[str, ca.Function]:
    """Generate C for CasADi functions, compile once (disk cache) and load them back.

    Returns {name: casadi.external Function}: same signature, evaluated as compiled code (fast
    numeric evaluation for shooting, Newton loops and the optimizer). Names must be unique C
    identifiers.
    """
    cg = ca.CodeGenerator(f"{tag}.c", {"with_header": False})
    for fn in functions:
        cg.add(fn)
    flags = [f for f in CFLAGS if f != "-fopenmp"]
    path = _compile(cg.dump(), tag, tuple(flags))
    return {fn.name(): ca.external(fn.name(), str(path)) for fn in functions}
