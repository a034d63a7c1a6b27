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
import platform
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

from .cemit import SIMD_DECLS, emit_lane_kernel
from .errors import CompileError

__all__ = [
    "CLibrary",
    "load_library",
    "cache_dir",
    "compile_external",
    "compile_source",
    "omp_threads",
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
#include <float.h>

/* Integrate ncases independent cases for nsteps RK4 steps of size dt, L cases at a time in the
   lanes of one block (struct-of-arrays, entry i of lane l at [i*L + l]); blocks in parallel.
   x0 (ncases, NX), p (ncases, NP) -> xf (ncases, NX); per-window extrema of the outputs
   ymax, ymin (ncases, nsteps / win_steps, NY); status (ncases): 0 ok, 1 non-finite state,
   2 state bound exceeded, 3 wall-time cap; fail_step (ncases). Optional rec (ncases, nrec, NX)
   stores the state every rec_every steps (rec may be NULL). A failed lane keeps its last
   finite state (its lane goes on computing, masked out) and the other lanes go on.
   Early stop (stop_floor > 0): a case whose amplitude max|y_j| (j < nw) over a window is below
   stop_floor, not above that of the window before, which was below stop_floor too, has
   decayed onto the equilibrium: it stops there with status 0, fail_step = its last step, and
   its remaining windows repeat the last one. */
int shimmy_ensemble(int ncases, const double* x0, const double* p, double dt, long nsteps,
                    long win_steps, const double* xbound, double max_seconds, int nthreads,
                    double* xf, double* ymax, double* ymin, int* status, long* fail_step,
                    long rec_every, double* rec, double stop_floor, int nw) {
  long nwin = nsteps / win_steps;
  long nrec = rec_every > 0 ? nsteps / rec_every : 0;
  int nblk = (ncases + L - 1) / L;
  if (nthreads > 0) omp_set_num_threads(nthreads);
  #pragma omp parallel for schedule(dynamic, 1)
  for (int b = 0; b < nblk; b++) {
    double x[NX * L], xt[NX * L], xn[NX * L], k1[NX * L], k2[NX * L], k3[NX * L], k4[NX * L];
    double y[NY * L], wmax[NY * L], wmin[NY * L], live[NX * L], xb[NX * L];
    double pp[NP * L], hf[NHF * L + 1], hh[NHH * L + 1];
    int cs[L], st[L];
    long fs[L];
    double aprev[L];
    for (int l = 0; l < L; l++) {
      int c = b * L + l;
      cs[l] = c < ncases ? c : ncases - 1;
      for (int i = 0; i < NX; i++) {
        x[i * L + l] = x0[(long)cs[l] * NX + i];
        live[i * L + l] = 1.0;
        xb[i * L + l] = xbound[i];
      }
      for (int j = 0; j < NP; j++) pp[j * L + l] = p[(long)cs[l] * NP + j];
      for (int j = 0; j < NY; j++) { wmax[j * L + l] = -INFINITY; wmin[j * L + l] = INFINITY; }
      st[l] = 0; fs[l] = -1; aprev[l] = INFINITY;
      if (c < ncases)
        for (long k = 0; k < nwin * NY; k++) {
          ymax[(long)c * nwin * NY + k] = -INFINITY; ymin[(long)c * nwin * NY + k] = INFINITY;
        }
    }
    shm_f_pre(pp, hf);
    shm_h_pre(pp, hh);
    int nlive = L;
    double tstart = omp_get_wtime();
    for (long s = 0; s < nsteps && nlive > 0; s++) {
      long wi = s / win_steps;
      shm_f(x, hf, k1);
      #pragma omp simd
      for (int q = 0; q < NX * L; q++) xt[q] = x[q] + 0.5 * dt * k1[q];
      shm_f(xt, hf, k2);
      #pragma omp simd
      for (int q = 0; q < NX * L; q++) xt[q] = x[q] + 0.5 * dt * k2[q];
      shm_f(xt, hf, k3);
      #pragma omp simd
      for (int q = 0; q < NX * L; q++) xt[q] = x[q] + dt * k3[q];
      shm_f(xt, hf, k4);
      int flag = 0;
      #pragma omp simd reduction(|:flag)
      for (int q = 0; q < NX * L; q++) {
        double v = x[q] + dt / 6.0 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q]);
        xn[q] = v;
        flag |= (live[q] != 0.0) & !(fabs(v) <= xb[q]);
      }
      if (flag) { /* some live lane left the finite/bounded set: it stops at step s */
        for (int l = 0; l < L; l++) {
          if (live[l] == 0.0) continue;
          int bad = 0;
          for (int i = 0; i < NX; i++) {
            double v = xn[i * L + l];
            if (!isfinite(v)) bad = 1;
            else if (fabs(v) > xbound[i] && bad == 0) bad = 2;
          }
          if (!bad) continue;
          st[l] = bad; fs[l] = s; nlive--;
          for (int i = 0; i < NX; i++) live[i * L + l] = 0.0;
          int c = b * L + l;
          if (c < ncases && wi < nwin)
            for (int j = 0; j < NY; j++) {
              ymax[((long)c * nwin + wi) * NY + j] = wmax[j * L + l];
              ymin[((long)c * nwin + wi) * NY + j] = wmin[j * L + l];
            }
        }
      }
      #pragma omp simd
      for (int q = 0; q < NX * L; q++) x[q] = live[q] != 0.0 ? xn[q] : x[q];
      shm_h(x, hh, y);
      #pragma omp simd
      for (int q = 0; q < NY * L; q++) {
        double lv = live[(q % L)];
        if (lv != 0.0 && y[q] > wmax[q]) wmax[q] = y[q];
        if (lv != 0.0 && y[q] < wmin[q]) wmin[q] = y[q];
      }
      int wend = (s + 1) % win_steps == 0 && wi < nwin;
      int tcap = max_seconds > 0 && (s & 1023) == 0 && omp_get_wtime() - tstart > max_seconds;
      if (wend || tcap || s + 1 == nsteps) {
        for (int l = 0; l < L; l++) {
          int c = b * L + l;
          if (live[l] == 0.0) continue;
          if (c < ncases && wi < nwin)
            for (int j = 0; j < NY; j++) {
              ymax[((long)c * nwin + wi) * NY + j] = wmax[j * L + l];
              ymin[((long)c * nwin + wi) * NY + j] = wmin[j * L + l];
            }
          if (wend && stop_floor > 0 && wi < nwin) {
            double a = 0.0;
            for (int j = 0; j < nw; j++) {
              double m = fmax(fabs(wmax[j * L + l]), fabs(wmin[j * L + l]));
              a = m > a ? m : a;
            }
            if (a < stop_floor && aprev[l] < stop_floor && a <= aprev[l]) {
              fs[l] = s; nlive--;
              for (int i = 0; i < NX; i++) live[i * L + l] = 0.0;
              if (c < ncases)
                for (long w2 = wi + 1; w2 < nwin; w2++)
                  for (int j = 0; j < NY; j++) {
                    ymax[((long)c * nwin + w2) * NY + j] = wmax[j * L + l];
                    ymin[((long)c * nwin + w2) * NY + j] = wmin[j * L + l];
                  }
            }
            aprev[l] = a;
          }
          if (wend)
            for (int j = 0; j < NY; j++) {
              wmax[j * L + l] = -INFINITY; wmin[j * L + l] = INFINITY;
            }
          if (tcap && live[l] != 0.0) { st[l] = 3; fs[l] = s; }
        }
        if (tcap) nlive = 0;
      }
      if (rec && (s + 1) % rec_every == 0) {
        long ri = (s + 1) / rec_every - 1;
        for (int l = 0; l < L; l++) {
          int c = b * L + l;
          if (c < ncases && live[l] != 0.0 && ri < nrec)
            for (int i = 0; i < NX; i++) rec[((long)c * nrec + ri) * NX + i] = x[i * L + l];
        }
      }
    }
    for (int l = 0; l < L; l++) {
      int c = b * L + l;
      if (c >= ncases) continue;
      for (int i = 0; i < NX; i++) xf[(long)c * NX + i] = x[i * L + l];
      status[c] = st[l]; fail_step[c] = fs[l];
    }
  }
  return 0;
}
"""


def _simd_doubles() -> int:
    """Doubles per vector register of this CPU (8 with AVX-512, else 4; Linux flags)."""
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return 4
    return 8 if " avx512f" in flags else 4


#: Cases per SIMD block of the ensemble driver: the doubles of one vector register of this CPU
#: (the kernels are compiled with -march=native), or SHIMMY_LANES.
LANES = int(os.environ.get("SHIMMY_LANES") or _simd_doubles())

#: Math libraries: glibc's vector math (libmvec) where the lane kernels call it.
_LIBM = (
    ["-lmvec", "-lm"] if (sys.platform == "linux" and platform.machine() == "x86_64") else ["-lm"]
)
CFLAGS = [
    "-O3",
    "-march=native",
    "-fno-math-errno",
    "-fno-tree-sink",
    "-fopenmp",
    "-shared",
    "-fPIC",
]

#: Longest wait (s) for another process's compilation of the same library before giving up.
LOCK_TIMEOUT_S = 600.0
#: File in the cache folder with one line per compilation (time, host, pid, library, seconds).
BUILD_LOG = "build.log"


def cache_dir() -> Path:
    """Directory of compiled model libraries (``SHIMMY_CACHE_DIR`` or ``~/.cache/shimmy``)."""
    d = Path(os.environ.get("SHIMMY_CACHE_DIR", Path.home() / ".cache" / "shimmy"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def generate_source(model, tag: str, lanes: int | None = None) -> str:
    """C source: the model's right-hand side f and outputs h as lane kernels
    (:mod:`dynamics.cemit`) plus the blocked RK4 driver."""
    x, pf, xdot, y = model.symbols
    lanes = LANES if lanes is None else int(lanes)
    kf = emit_lane_kernel(ca.Function("f", [x, pf], [ca.densify(xdot)]), "shm_f", lanes)
    kh = emit_lane_kernel(ca.Function("h", [x, pf], [ca.densify(y)]), "shm_h", lanes)
    head = (
        "#include <math.h>\n#include <stdlib.h>\n#include <string.h>\n#include <omp.h>\n"
        f"/* model {tag} */\n#define NX {model.nx}\n#define NP {model.np_full}\n"
        f"#define NY {model.ny}\n#define L {lanes}\n"
        f"#define NHF {kf.n_hoisted}\n#define NHH {kh.n_hoisted}\n"
    )
    return head + SIMD_DECLS + kf.code + kh.code + DRIVER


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
            ctypes.c_double,
            ctypes.c_int,
        ]
        fn.restype = ctypes.c_int
        self._fn = fn

    def run(
        self,
        x0,
        p,
        dt,
        nsteps,
        win_steps,
        xbound,
        max_seconds=0.0,
        nthreads=0,
        rec_every=0,
        stop_floor=0.0,
        nw=0,
    ):
        """Integrate; returns (xf, ymax, ymin, status, fail_step, rec or None). stop_floor > 0
        (output units) stops decayed cases early (see the driver); nw: outputs it looks at."""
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
            float(stop_floor),
            int(nw),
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
            [cc, *flags, "-o", str(tmp_so), str(src), *_LIBM],
            capture_output=True,
            text=True,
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


def compile_source(source: str, tag: str, openmp: bool = True) -> Path:
    """Compile a complete C source (generated code and its driver) into a shared library,
    once per source and flags (disk cache, file lock); returns its path."""
    flags = CFLAGS if openmp else [f for f in CFLAGS if f != "-fopenmp"]
    return _compile(source, tag, tuple(flags))


#: CPUs of this machine (asked once: the compiled flows ask for their threads on every call).
_CPUS = os.cpu_count() or 1


def omp_threads(nthreads: int | None = None) -> int:
    """Threads of a compiled call: nthreads if given, else ``SHIMMY_THREADS``, else the CPUs."""
    if nthreads:
        return int(nthreads)
    env = os.environ.get("SHIMMY_THREADS")
    return int(env) if env else _CPUS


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
