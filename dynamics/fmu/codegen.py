"""The FMU's C sources: the model's equations as one-lane kernels of :mod:`dynamics.cemit`
(the expressions the sweep's simulator evaluates), the initial state of an excitation, and the
variable tables read by the FMI wrapper (``fmi2_wrapper.c``).

The kernels are plain C99 with libm: the vector math aliases of the ensemble simulator are
mapped back onto the libm functions, so the sources compile with any C compiler.
"""

from __future__ import annotations

import math
import re
import types
from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..cemit import emit_lane_kernel
from ..model import Model
from ..params import ParamSet
from ..simulate import DT
from .errors import FmuExportError
from .variables import VariableTable

__all__ = ["excitation_function", "model_sources"]


class _ObjectNumpy:
    """numpy with ``zeros`` giving arrays of CasADi zeros: lets a model's excitation function,
    written for floats, build its initial state from symbols."""

    def __getattr__(self, name: str):
        return getattr(np, name)

    @staticmethod
    def zeros(shape, dtype=None):
        n = int(np.prod(shape))
        out = np.empty(n, dtype=object)
        for i in range(n):
            out[i] = ca.SX(0)
        return out.reshape(shape)


class _SymbolicParams:
    """The parts of a :class:`ParamSet` an excitation reads, with SX values."""

    def __init__(self, ps: ParamSet, values: dict[str, ca.SX]) -> None:
        self._ps, self.values, self.specs = ps, values, ps.specs

    def __getitem__(self, name: str):
        spec, factor = self._ps.resolve(name)
        return self.values[spec.name] / factor


def excitation_function(model: Model, ps: ParamSet) -> ca.Function:
    """x0(A, p_full): the model's excitation as a CasADi function of the excitation A (rad) and
    the full parameter vector, so that the FMU recomputes it for the parameters it is given.

    The model's ``excitation`` is evaluated on symbols (its module's numpy replaced by one
    whose ``zeros`` holds symbols) and checked against the numeric one at ``ps``; an
    excitation that cannot be evaluated so raises :class:`FmuExportError`.
    """
    x, pf, _, _ = model.symbols
    a = ca.SX.sym("A")
    fn = model.excitation
    values = {s.name: pf[i] for i, s in enumerate(model.params)}
    try:
        code = fn.__code__
        glb = dict(fn.__globals__)
        glb["np"] = glb["numpy"] = _ObjectNumpy()
        traced = types.FunctionType(code, glb, fn.__name__, fn.__defaults__, fn.__closure__)
        x0 = traced(a, _SymbolicParams(ps, values))
        x0 = ca.vertcat(*[ca.SX(v) for v in np.asarray(x0, dtype=object).ravel()])
        f = ca.Function("x0", [a, pf], [x0])
    except Exception as exc:  # noqa: BLE001 - any failure means: cannot be traced
        raise FmuExportError(
            f"the excitation of model {model.name} cannot be written as C "
            f"({type(exc).__name__}: {exc})"
        ) from None
    if x0.numel() != model.nx:
        raise FmuExportError(f"the excitation of {model.name} gives {x0.numel()} states")
    p = model.pvec(ps, 0.0)
    for amp in (math.radians(2.0), math.radians(10.0)):
        got = np.asarray(f(amp, p)).ravel()
        want = model.excite(amp, ps)
        if not np.allclose(got, want, rtol=1e-12, atol=1e-15):
            raise FmuExportError(
                f"the excitation of {model.name} evaluated on symbols differs from the numeric one"
            )
    return f


def _libm_defines(code: str, kernels: Sequence[str]) -> str:
    """``#define shm_sin sin`` for every vector-math alias the kernels call."""
    names = sorted(set(re.findall(r"\bshm_(\w+)\(", code)) - set(kernels))
    return "".join(f"#define shm_{n} {n}\n" for n in names)


def _array(ctype: str, name: str, values: Sequence, fmt=None) -> str:
    fmt = fmt or _num
    body = ", ".join(fmt(v) for v in values) if values else "0"
    n = max(1, len(values))
    return f"const {ctype} {name}[{n}] = {{{body}}};\n"


def _c_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _num(v: float) -> str:
    v = float(v)
    if math.isinf(v):
        return "HUGE_VAL" if v > 0 else "(-HUGE_VAL)"
    return repr(v)


def model_sources(
    model: Model, ps: ParamSet, table: VariableTable, guid: str, kind: str
) -> dict[str, str]:
    """{file name: text} of ``model.h`` and ``model.c``."""
    x, pf, xdot, y = model.symbols
    kf = emit_lane_kernel(ca.Function("f", [x, pf], [ca.densify(xdot)]), "shm_f", 1, ld="1")
    kh = emit_lane_kernel(ca.Function("h", [x, pf], [ca.densify(y)]), "shm_h", 1, ld="1")
    x0 = excitation_function(model, ps)
    kx = emit_lane_kernel(x0, "shm_x0", 1, ld="1")
    kernels = kf.code + kh.code + kx.code
    vs = table.variables
    n_in = table.n_in
    params = vs[: table.n_params]
    mus = vs[table.vr_mu : table.vr_mu + table.n_mu]
    outs = vs[table.vr_out : table.vr_out + table.n_out]
    vr_state = table.vr_out + table.n_out
    head = f"""/* {model.name}: generated by shimmy (dynamics.fmu); see fmi2_wrapper.c */
#ifndef SHIMMY_MODEL_H
#define SHIMMY_MODEL_H
#define MODEL_IDENTIFIER {_c_string(model.name)}
#define MODEL_GUID {_c_string(guid)}
#define MODEL_CS {int(kind == "cs")}
#define MODEL_ME {int(kind == "me")}
#define MODEL_DT {DT!r}
#define NX {model.nx}
#define NP {model.np_full}
#define NY {model.ny}
#define NPAR {table.n_params}
#define NMU {table.n_mu}
#define NOUT {table.n_out}
#define NVR_IN {n_in}
#define VR_EXCITATION {table.vr_excitation}
#define VR_SPEED {table.vr_speed}
#define VR_MU {table.vr_mu}
#define VR_OUT {table.vr_out}
#define VR_STATE {vr_state}
#define VR_DER {vr_state + model.nx}
#define NHF {kf.n_hoisted}
#define NHH {kh.n_hoisted}
#define NHX {kx.n_hoisted}
extern const double MODEL_P_DEFAULT[], MODEL_XBOUND[], PAR_FACTOR[], OUT_FACTOR[];
extern const double VAR_START[], VAR_MIN[], VAR_MAX[];
extern const int PAR_INDEX[], MU_INDEX[], OUT_INDEX[];
extern const char* const VAR_NAME[];
extern const char* const VAR_UNIT[];
extern const char* const STATE_NAME[];
void model_prepare(const double* p, double* hf, double* hh, double* hx);
void model_rhs(const double* x, const double* hf, double* xdot);
void model_outputs(const double* x, const double* hh, double* y);
void model_initial(double a, const double* hx, double* x0);
#endif
"""
    bounds = model.state_bounds or (1e3,) * model.nx
    tables = (
        _array("double", "MODEL_P_DEFAULT", list(model.pvec(ps, 0.0)))
        + _array("double", "MODEL_XBOUND", list(bounds))
        + _array("double", "PAR_FACTOR", [v.factor for v in params])
        + _array("int", "PAR_INDEX", [v.index for v in params], str)
        + _array("int", "MU_INDEX", [v.index for v in mus], str)
        + _array("int", "OUT_INDEX", [v.index for v in outs], str)
        + _array("double", "OUT_FACTOR", [v.factor for v in outs])
        + _array("double", "VAR_START", [v.start for v in vs[:n_in]])
        + _array("double", "VAR_MIN", [v.lo for v in vs[:n_in]], _num)
        + _array("double", "VAR_MAX", [v.hi for v in vs[:n_in]], _num)
        + _array("char* const", "VAR_NAME", [v.name for v in vs[:n_in]], _c_string)
        + _array(
            "char* const",
            "VAR_UNIT",
            ["" if v.unit == "-" else v.unit for v in vs[:n_in]],
            _c_string,
        )
        + _array("char* const", "STATE_NAME", list(model.state_names), _c_string)
    )
    body = f"""/* {model.name}: equations, outputs and excitation (generated by shimmy) */
#include <math.h>
#include "model.h"
#if defined(_MSC_VER)
#define restrict __restrict
#endif
{_libm_defines(kernels, ("f", "h", "x0", "f_pre", "h_pre", "x0_pre"))}
{kernels}
{tables}
void model_prepare(const double* p, double* hf, double* hh, double* hx) {{
  shm_f_pre(p, hf);
  shm_h_pre(p, hh);
  shm_x0_pre(p, hx);
}}
void model_rhs(const double* x, const double* hf, double* xdot) {{ shm_f(x, hf, xdot); }}
void model_outputs(const double* x, const double* hh, double* y) {{ shm_h(x, hh, y); }}
void model_initial(double a, const double* hx, double* x0) {{ shm_x0(&a, hx, x0); }}
"""
    return {"model.h": head, "model.c": body}
