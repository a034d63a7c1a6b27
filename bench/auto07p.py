"""AUTO-07p driver for the benchmark against AUTO (``bench/vs_auto.py``).

Writes AUTO's inputs from shimmy's own model definition and reads AUTO's outputs back:

* the equation file (C, as AUTO's C demos): ``func`` evaluates the vector field and, on request,
  the analytic Jacobians DFDU (ndim, ndim) and DFDP (ndim, 2); both come from CasADi's C code
  generation of ``model.f`` and its exact Jacobians. ``stpnt``, ``bcnd``, ``icnd``, ``fopt`` and
  ``pvls`` are stubs (periodic problems need none of them; the start is a ``dat`` file).
* AUTO's units: state U(1..ndim) = the model's state (SI: rad, rad/s), time in s (AUTO scales it
  by the period PAR(11) itself), PAR(1) = forward speed in **km/h**, PAR(2) = the second
  continuation parameter (caster) in its edge unit (**degrees**). Every other parameter is a
  constant of the generated file (its value from the given :class:`ParamSet`).
* the constants (AUTO-07p's keyword format of ``c.NAME`` files, given to the executable as
  fort.2 as AUTO's ``@r`` does), the starting orbit ``start.dat`` (time column in s, then the
  state; AUTO rescales time to [0, 1] and puts the period in PAR(11)),
* runs of the executable (linked with gfortran against AUTO's objects as AUTO's own
  ``cmds.make`` does), timed as a process, and the parsing of the ``b.`` (fort.7) and ``s.``
  (fort.8) files for the labelled special points (LP = fold of cycles).

AUTO itself comes from Debian (``apt-get install auto-07p``); :func:`ensure_auto` installs it when
it is missing and the process may. Nothing of AUTO's code is part of this repository.
"""

from __future__ import annotations

import glob
import os
import re
import resource
import shutil
import subprocess
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from dynamics.errors import ShimmyError
from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.units import KMH

__all__ = [
    "AUTO_PACKAGE",
    "TYPE_NAMES",
    "AutoUnavailable",
    "AutoInstall",
    "AutoRun",
    "BranchRow",
    "find_auto",
    "ensure_auto",
    "equation_source",
    "constants_text",
    "orbit_samples",
    "write_dat",
    "build_equations",
    "COMMON_CONSTANTS",
    "branch_constants",
    "fold_constants",
    "ProcessTiming",
    "timed_process",
    "run_auto",
    "parse_b",
]

#: Debian packages: AUTO-07p itself and the Fortran compiler its link step needs.
AUTO_PACKAGE = "auto-07p"
_APT_PACKAGES = ("auto-07p", "gfortran")
_AUTO_DIR_DEFAULT = "/usr/lib/auto-07p"
#: AUTO's point types in the b. file (fort.7), as its parseB names them ("" = unlabelled).
TYPE_NAMES = {0: "", 1: "BP", 2: "LP", 3: "HB", 4: "RG", -4: "UZ", 5: "LP", 6: "BP", 7: "PD"}
TYPE_NAMES.update({8: "TR", 9: "EP", -9: "MX"})


class AutoUnavailable(ShimmyError):
    """AUTO-07p (or the compilers to link an equation file) is missing and cannot be installed
    here; ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class AutoInstall:
    """Where AUTO lives: auto_dir holds include/, lib/ (objects and libauto_c.a); cc, fc: the C
    and Fortran compilers used for the equation file and the link."""

    auto_dir: Path
    cc: str
    fc: str

    @property
    def objects(self) -> list[str]:
        return sorted(glob.glob(str(self.auto_dir / "lib" / "*.o")))


@dataclass
class BranchRow:
    """One row of a b. file: branch number, point number (negative = stable solution, AUTO's
    convention), type name ("" regular, "LP", "UZ", "EP", ...), label (0 = unlabelled) and the
    columns by AUTO's header names (e.g. "v_kmh", "PERIOD", "L2-NORM")."""

    branch: int
    point: int
    type: str
    label: int
    values: dict[str, float] = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        return self.point < 0


@dataclass
class AutoRun:
    """One AUTO run: wall_seconds and cpu_seconds of the process, exit code, the c. (the
    constants given), b., s. and d. texts and stdout. ok is False when the process failed;
    message then says why."""

    wall_seconds: float
    cpu_seconds: float
    returncode: int
    c: str
    b: str
    s: str
    d: str
    stdout: str
    ok: bool
    message: str = ""

    @property
    def rows(self) -> list[BranchRow]:
        return parse_b(self.b)

    def labelled(self, kind: str) -> list[BranchRow]:
        """The labelled rows of one type ("LP", "UZ", "EP", ...), in output order."""
        return [r for r in self.rows if r.type == kind and r.label > 0]


# --------------------------------------------------------------------------- installation
def find_auto() -> AutoInstall | None:
    """The usable AUTO-07p installation (AUTO_DIR, else Debian's /usr/lib/auto-07p) with gcc
    and gfortran, or None."""
    auto_dir = Path(os.environ.get("AUTO_DIR", _AUTO_DIR_DEFAULT))
    cc, fc = shutil.which("gcc") or shutil.which("cc"), shutil.which("gfortran")
    inst = AutoInstall(auto_dir, cc or "", fc or "")
    lib_ok = bool(inst.objects) and (auto_dir / "lib" / "libauto_c.a").is_file()
    if cc and fc and lib_ok and (_include_dir(inst) / "auto_f2c.h").is_file():
        return inst
    return None


def _include_dir(inst: AutoInstall) -> Path:
    """AUTO's C headers: AUTO_DIR/include (a source build), else /usr/include (Debian)."""
    d = inst.auto_dir / "include"
    return d if (d / "auto_f2c.h").is_file() else Path("/usr/include")


def ensure_auto(install: bool = True) -> AutoInstall:
    """AUTO-07p, installed from Debian (``apt-get install auto-07p gfortran``) when missing.

    Raises :class:`AutoUnavailable` if it is missing and cannot be installed (not root, no
    apt-get, or the install failed)."""
    inst = find_auto()
    if inst is not None:
        return inst
    if not install:
        raise AutoUnavailable("AUTO-07p is not installed (apt-get install auto-07p gfortran)")
    apt = shutil.which("apt-get")
    if apt is None or os.geteuid() != 0:
        raise AutoUnavailable("AUTO-07p is missing and apt-get as root is not available")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    cmd = [apt, "install", "-y", "-q", *_APT_PACKAGES]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if r.returncode != 0:  # a stale package list: update once and retry
        subprocess.run([apt, "update", "-q"], capture_output=True, text=True, env=env)
        r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    inst = find_auto()
    if inst is None:
        tail = (r.stderr or r.stdout).strip().splitlines()[-3:]
        raise AutoUnavailable(f"apt-get install {' '.join(_APT_PACKAGES)} failed: {tail}")
    return inst


# --------------------------------------------------------------------------- equation file
_EQUATIONS = r"""/* AUTO-07p equation file for shimmy model {name}, generated by bench/auto07p.py
   from the model's CasADi definition (do not edit). Units: U(1..{nx}) = the model state
   (SI), time in s, PAR(1) = speed (km/h), PAR(2) = {qname} ({qunit}); PAR(11) = period (s),
   set by AUTO. Every other model parameter is a constant (values of the given parameter set). */
{casadi}
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp,
         const doublereal *par, integer ijac, doublereal *f, doublereal *dfdu,
         doublereal *dfdp)
{{
  /* f = vector field (ndim,); dfdu (ndim, ndim) and dfdp (ndim, NPAR) column-major, only
     columns PAR(1), PAR(2) written (AUTO itself adds the period column) */
  const casadi_real *arg[2];
  casadi_real *res[3];
  casadi_real w[{sz_w}];
  casadi_int iw[{sz_iw}];
  arg[0] = u;
  arg[1] = par;
  res[0] = f;
  if (ijac == 0) return shm_f(arg, res, iw, w, 0);
  res[1] = dfdu;
  res[2] = ijac == 2 ? dfdp : 0;
  return shm_jac(arg, res, iw, w, 0);
}}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{{
  /* parameters of the start; the state comes from the dat file */
  par[0] = {v0_kmh!r};
  par[1] = {q0!r};
  return 0;
}}

int bcnd(integer ndim, const doublereal *par, const integer *icp, integer nbc,
         const doublereal *u0, const doublereal *u1, integer ijac, doublereal *fb,
         doublereal *dbc)
{{
  return 0;
}}

int icnd(integer ndim, const doublereal *par, const integer *icp, integer nint,
         const doublereal *u, const doublereal *uold, const doublereal *udot,
         const doublereal *upold, integer ijac, doublereal *fi, doublereal *dint)
{{
  return 0;
}}

int fopt(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *fs, doublereal *dfdu, doublereal *dfdp)
{{
  return 0;
}}

int pvls(integer ndim, const doublereal *u, doublereal *par)
{{
  return 0;
}}
"""


def _auto_functions(model: Model, ps: ParamSet, param: str) -> tuple[ca.Function, ca.Function]:
    """CasADi functions in AUTO's units: shm_f(u, par2) -> f and shm_jac(u, par2) -> (f, dfdu,
    dfdp); par2 = (speed km/h, param in its edge unit); dfdu (nx, nx), dfdp (nx, 2) dense."""
    spec = model.params[model.index(param)]
    u = ca.SX.sym("u", model.nx)
    par = ca.SX.sym("par", 2)
    pf = ca.SX(ca.DM(model.pvec(ps, 0.0)))
    pf[model.index(param)] = par[1] * spec.edge_factor
    pf[model.n_params] = par[0] * KMH
    f = model.f(u, pf)
    shm_f = ca.Function("shm_f", [u, par], [f])
    jac = [ca.densify(ca.jacobian(f, u)), ca.densify(ca.jacobian(f, par))]
    shm_jac = ca.Function("shm_jac", [u, par], [f, *jac])
    return shm_f, shm_jac


def equation_source(model: Model, ps: ParamSet, v0_kmh: float = 40.0, param: str = "caster") -> str:
    """C source of the AUTO equation file: FUNC and the analytic DFDU/DFDP of ``model.f`` in
    AUTO's units (PAR(1) speed km/h, PAR(2) = ``param`` in its edge unit), the other parameters
    fixed at ``ps``; STPNT sets PAR(1) = v0_kmh and PAR(2) = the value of ``param`` in ps."""
    spec = model.params[model.index(param)]
    fns = _auto_functions(model, ps, param)
    cg = ca.CodeGenerator("shimmy_auto", {"with_header": False, "with_export": False})
    for fn in fns:
        cg.add(fn)
    return _EQUATIONS.format(
        name=model.name,
        nx=model.nx,
        qname=param,
        qunit=spec.edge_unit or spec.unit,
        casadi=cg.dump(),
        sz_w=max(1, *(fn.sz_w() for fn in fns)),
        sz_iw=max(1, *(fn.sz_iw() for fn in fns)),
        v0_kmh=float(v0_kmh),
        q0=float(spec.to_edge(ps.values[param])),
    )


def build_equations(inst: AutoInstall, workdir: Path, name: str, source: str) -> Path:
    """Write ``NAME.c`` and compile/link it into ``NAME.exe`` as AUTO's cmds.make does (gcc -c,
    then gfortran -fopenmp with AUTO's objects and libauto_c). Raises AutoUnavailable on a
    compiler failure (with its message)."""
    workdir.mkdir(parents=True, exist_ok=True)
    src, obj, exe = (workdir / f"{name}{ext}" for ext in (".c", ".o", ".exe"))
    src.write_text(source)
    steps = [
        [inst.cc, "-O2", "-fPIC", f"-I{_include_dir(inst)}", "-c", str(src), "-o", str(obj)],
        [
            inst.fc,
            "-O2",
            "-fopenmp",
            f"-L{inst.auto_dir / 'lib'}",
            str(obj),
            *inst.objects,
            "-o",
            str(exe),
            "-lauto_c",
        ],
    ]
    for cmd in steps:
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise AutoUnavailable(f"{Path(cmd[0]).name} failed: {r.stderr.strip()[-2000:]}")
    return exe


# --------------------------------------------------------------------------- inputs
def _fmt(value) -> str:
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return repr(value) if isinstance(value, (str, float)) else str(value)


def constants_text(constants: Mapping[str, object]) -> str:
    """AUTO-07p constants file (keyword format, one ``KEY = value`` a line; dicts as {i: x},
    lists as [..], strings quoted)."""
    return "".join(f"{k} = {_fmt(v)}\n" for k, v in constants.items())


def orbit_samples(
    model: Model, ps: ParamSet, speed: float, x0: np.ndarray, period_s: float, n: int = 1000
) -> tuple[np.ndarray, np.ndarray]:
    """One period of the orbit through x0 at speed (m/s), sampled at n + 1 equally spaced times
    by CVODES on ``model.f`` (rtol 1e-10): t (n+1,) s and X (n+1, nx); the last row is replaced
    by the first (closing the orbit exactly as AUTO's periodic data expect)."""
    x = ca.SX.sym("x", model.nx)
    p = ca.DM(model.pvec(ps, speed))
    ode = {"x": x, "ode": model.f(x, p)}
    t = np.linspace(0.0, period_s, n + 1)
    opts = {"abstol": 1e-12, "reltol": 1e-10, "max_num_steps": 100000}
    integ = ca.integrator("orbit", "cvodes", ode, 0.0, t[1:], opts)
    X = np.asarray(integ(x0=np.asarray(x0, dtype=float))["xf"]).T
    X = np.vstack([np.asarray(x0, dtype=float)[None, :], X])
    X[-1] = X[0]
    return t, X


def write_dat(path: Path, t: np.ndarray, X: np.ndarray) -> None:
    """AUTO data file: one row per time, the time (s) then the state, in %.17e."""
    np.savetxt(path, np.column_stack([t, X]), fmt="%.17e")


#: Settings shared by the AUTO runs of the benchmark: NCOL 4 Gauss collocation points, mesh
#: adaption every 3 steps, analytic Jacobians (JAC=1), the period not in the arclength norm,
#: Newton tolerances 1e-8. DSMAX 2 and ITMX 20: with DSMAX 5 AUTO's fold test function jumps
#: across the sharp fold at 10.95 km/h and its secant location stops up to 4e-3 km/h away (NTST
#: 200) or gives up after 8 iterations (NTST 40: no LP labelled).
COMMON_CONSTANTS: dict[str, object] = {
    **dict(IPS=2, NCOL=4, IAD=3, IPLT=0, NBC=0, NINT=0, NPR=100000, MXBF=0, IID=2, NPAR=11),
    **dict(ITMX=20, ITNW=7, NWTN=3, JAC=1, EPSL=1e-8, EPSU=1e-8, EPSS=1e-6),
    **dict(DSMIN=1e-4, DSMAX=2.0, IADS=1, THL={11: 0.0}, THU={}),
}


def branch_constants(
    ndim: int, ntst: int, v0_kmh: float, v_min_kmh: float, v_max_kmh: float, nmx: int = 600
) -> dict[str, object]:
    """Constants of the one-parameter run: the cycle branch in PAR(1) (km/h) from the orbit in
    start.dat, folds detected (ILP=1), Floquet multipliers and their tests on (ISP=2). The run
    stops at the speed range or when the branch comes back to the start speed a second time
    (UZR at v0, STOP UZ2: the first return is the other side of the isola): one full loop."""
    run = dict(NDIM=ndim, IRS=0, ILP=1, ICP=[1, 11], NTST=ntst, ISP=2, ISW=1, NMX=nmx, DS=0.5)
    stop = dict(RL0=v_min_kmh, RL1=v_max_kmh, UZR={1: v0_kmh}, STOP=["UZ2"], dat="start")
    return {**run, **stop, **COMMON_CONSTANTS}


def fold_constants(
    ndim: int,
    ntst: int,
    label: int,
    ds: float,
    bounds: tuple[float, float, float, float],
    nmx: int = 600,
) -> dict[str, object]:
    """Constants of the two-parameter run: the fold of cycles at ``label`` continued in
    (PAR(1) km/h, PAR(2)) with AUTO's extended system (ISW=2, ICP = 1, 2, 11), direction by the
    sign of ds. bounds = (v_min_kmh, v_max_kmh, q_min, q_max): the run stops exactly on them
    (UZSTOP). No Floquet multipliers (ISP=0). From a branch's LP label AUTO first only builds
    the extended start (a few steps, EP); the curve itself is the restart from that EP."""
    v_lo, v_hi, q_lo, q_hi = bounds
    pad = 0.01 * (v_hi - v_lo)
    run = dict(NDIM=ndim, IRS=label, ILP=0, ICP=[1, 2, 11], NTST=ntst, ISP=0, ISW=2, NMX=nmx)
    stop = dict(DS=ds, RL0=v_lo - pad, RL1=v_hi + pad, UZSTOP={1: [v_lo, v_hi], 2: [q_lo, q_hi]})
    return {**run, **stop, **COMMON_CONSTANTS}


# --------------------------------------------------------------------------- runs and outputs
@dataclass
class ProcessTiming:
    """A finished child process: exit code (-1: timed out), stdout + stderr, wall_seconds and
    cpu_seconds (user + system of the child and its threads, from the kernel's accounting)."""

    returncode: int
    output: str
    wall_seconds: float
    cpu_seconds: float
    message: str = ""


def timed_process(
    cmd: Sequence[str],
    cwd: Path | None = None,
    env: Mapping[str, str] | None = None,
    timeout: float = 1800.0,
) -> ProcessTiming:
    """Run cmd to completion and time it (wall clock and CPU). Never raises on the child's
    failure or a timeout: they are in returncode and message."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    try:
        r = subprocess.run(
            list(cmd),
            cwd=cwd,
            env=dict(env) if env is not None else None,
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        rc, out, msg = r.returncode, r.stdout + r.stderr, ""
    except subprocess.TimeoutExpired as e:
        rc, out, msg = -1, str(e.stdout or ""), f"timed out after {timeout:.0f} s"
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return ProcessTiming(rc, out, wall, cpu, msg)


def run_auto(
    exe: Path,
    workdir: Path,
    constants: Mapping[str, object],
    start: str | None = None,
    threads: int = 2,
    timeout: float = 1800.0,
) -> AutoRun:
    """Run the AUTO executable once in workdir with these constants (written as fort.2) and
    optionally a start solution (the text of an s. file, written as fort.3), with
    OMP_NUM_THREADS=threads, timed as a process. Returns the b./s./d. outputs (fort.7/8/9);
    failure is an AutoRun with ok False and a message, never an exception."""
    for f in ("fort.2", "fort.3", "fort.7", "fort.8", "fort.9"):
        (workdir / f).unlink(missing_ok=True)
    c = constants_text(constants)
    (workdir / "fort.2").write_text(c)
    if start is not None:
        (workdir / "fort.3").write_text(start)
    env = dict(os.environ, OMP_NUM_THREADS=str(int(threads)))
    pt = timed_process([str(exe)], cwd=workdir, env=env, timeout=timeout)

    def read(f: str) -> str:
        p = workdir / f
        return p.read_text() if p.is_file() else ""

    b, s, d = read("fort.7"), read("fort.8"), read("fort.9")
    ok = pt.returncode == 0 and bool(b)
    msg = pt.message
    if not ok and not msg:
        msg = f"AUTO exited with {pt.returncode}: {pt.output.strip()[-500:]}"
    return AutoRun(pt.wall_seconds, pt.cpu_seconds, pt.returncode, c, b, s, d, pt.output, ok, msg)


def _type_name(ty: int) -> str:
    """Point type name; a two-parameter run adds tens to the code (-54: UZ on a fold curve)."""
    base = ty % 10 if ty >= 0 else -((-ty) % 10)
    return TYPE_NAMES.get(base, str(ty))


def parse_b(text: str) -> list[BranchRow]:
    """Rows of a b. file (fort.7). Header lines start with '0'; the one that holds PT TY LAB
    names the value columns (names may contain single spaces, columns are separated by more)."""
    rows: list[BranchRow] = []
    names: list[str] = []
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "0":
            head = re.split(r"\s{2,}", line.strip())
            if head[1:4] == ["PT", "TY", "LAB"]:
                names = head[4:]
            continue
        try:
            br, pt, ty, lab = (int(v) for v in parts[:4])
            vals = [float(v.replace("D", "E")) for v in parts[4:]]
        except ValueError:
            continue
        rows.append(BranchRow(br, pt, _type_name(ty), lab, dict(zip(names, vals))))
    return rows
