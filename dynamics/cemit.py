"""C emitter for CasADi SX functions evaluated on many cases at once (SIMD lanes).

CasADi's own code generator writes scalar C for one case on a shared work vector. For the
ensemble simulator the same expression graph is written here as straight-line C over SSA
variables inside a ``#pragma omp simd`` loop over L lanes (cases), data in struct-of-arrays
layout ``a[i*L + l]``: the compiler then evaluates L cases per instruction in vector registers
(AVX2/AVX-512 with ``-march=native``; transcendental functions from glibc's libmvec). Sub-
expressions that depend on the parameters only (not on the state) are split off into a
separate function evaluated once per case, not at every right-hand-side call; that changes no
arithmetic, only where it is done. More generally every value is computed at the outermost of
up to three levels its arguments allow (per lane, per call of ``NAME_pre``, per call of
``NAME_const``), which the compiled shooting flow uses for its sensitivity lanes. Where there
are no lanes (one case), libm calls of one function that do not depend on each other are
batched into one vector call.

The operation set is CasADi's; an operation missing from ``_BIN``/``_UN`` raises
:class:`CompileError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .errors import CompileError

__all__ = ["LaneKernel", "emit_lane_kernel", "flop_count", "SIMD_DECLS"]

_BIN = {
    ca.OP_ADD: "({0}+{1})",
    ca.OP_SUB: "({0}-{1})",
    ca.OP_MUL: "({0}*{1})",
    ca.OP_DIV: "({0}/{1})",
    ca.OP_POW: "pow({0},{1})",
    ca.OP_CONSTPOW: "pow({0},{1})",
    ca.OP_LT: "({0}<{1}?1.0:0.0)",
    ca.OP_LE: "({0}<={1}?1.0:0.0)",
    ca.OP_EQ: "({0}=={1}?1.0:0.0)",
    ca.OP_NE: "({0}!={1}?1.0:0.0)",
    ca.OP_AND: "(({0}!=0.0&&{1}!=0.0)?1.0:0.0)",
    ca.OP_OR: "(({0}!=0.0||{1}!=0.0)?1.0:0.0)",
    ca.OP_IF_ELSE_ZERO: "({0}!=0.0?{1}:0.0)",
    ca.OP_FMIN: "({0}<{1}?{0}:{1})",
    ca.OP_FMAX: "({0}>{1}?{0}:{1})",
    ca.OP_ATAN2: "atan2({0},{1})",
    ca.OP_COPYSIGN: "copysign({0},{1})",
    ca.OP_FMOD: "fmod({0},{1})",
    ca.OP_HYPOT: "hypot({0},{1})",
}
_UN = {
    ca.OP_ASSIGN: "{0}",
    ca.OP_NEG: "(-{0})",
    ca.OP_SQ: "({0}*{0})",
    ca.OP_TWICE: "(2.*{0})",
    ca.OP_INV: "(1./{0})",
    ca.OP_NOT: "({0}==0.0?1.0:0.0)",
    ca.OP_FABS: "fabs({0})",
    ca.OP_SQRT: "sqrt({0})",
    ca.OP_SIGN: "({0}<0.0?-1.0:({0}>0.0?1.0:{0}))",
    ca.OP_FLOOR: "floor({0})",
    ca.OP_CEIL: "ceil({0})",
    ca.OP_EXP: "exp({0})",
    ca.OP_LOG: "log({0})",
    ca.OP_SIN: "sin({0})",
    ca.OP_COS: "cos({0})",
    ca.OP_TAN: "tan({0})",
    ca.OP_ASIN: "asin({0})",
    ca.OP_ACOS: "acos({0})",
    ca.OP_ATAN: "atan({0})",
    ca.OP_SINH: "sinh({0})",
    ca.OP_COSH: "cosh({0})",
    ca.OP_TANH: "tanh({0})",
    ca.OP_ASINH: "asinh({0})",
    ca.OP_ACOSH: "acosh({0})",
    ca.OP_ATANH: "atanh({0})",
    ca.OP_ERF: "erf({0})",
    ca.OP_LOG1P: "log1p({0})",
    ca.OP_EXPM1: "expm1({0})",
}
#: libm functions with vector variants in glibc's libmvec, called under their own C names
#: (asm aliases of the libm symbols): math.h declares the vector variants only under
#: -ffast-math (which would also drop the non-finite checks), and a plain sin next to a cos of
#: the same argument would be merged by the compiler into a scalar-only sincos.
_VEC1 = ("exp", "log", "sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh")
_VEC1 += ("asinh", "acosh", "atanh", "erf", "log1p", "expm1")
_VEC2 = ("pow", "atan2", "hypot")
_CALLS = _VEC1 + _VEC2
SIMD_DECLS = "".join(
    "#if defined(__x86_64__) && defined(__GLIBC__)\n#pragma omp declare simd notinbranch\n"
    f"#endif\ndouble shm_{fn}({', '.join(['double'] * (1 if fn in _VEC1 else 2))})"
    f' __asm__("{fn}") __attribute__((const, nothrow, leaf));\n'
    for fn in _CALLS
)


def _aliased(template: str) -> str:
    name = template.split("(", 1)[0]
    return f"shm_{template}" if name in _CALLS else template


_BIN = {k: _aliased(v) for k, v in _BIN.items()}
_UN = {k: _aliased(v) for k, v in _UN.items()}


@dataclass(frozen=True)
class LaneKernel:
    """C text of one function on L lanes: ``NAME_pre`` and ``NAME(x, hp, out)`` (and
    ``NAME_const`` where the function has a third, per-call input; n_const values in hc).

    Arrays in struct-of-arrays layout (entry i of lane l at ``[i*L + l]``): p (np, L), hp
    (n_hoisted, L) parameter-only values, x (nx, L), out (n_out, L). flops: arithmetic
    operations of one evaluation after hoisting (library calls counted once; see
    :func:`flop_count`); calls: library function calls per evaluation.
    """

    name: str
    code: str
    n_hoisted: int
    n_out: int
    flops: int
    calls: int
    n_const: int = 0


def _lit(v: float) -> str:
    """C literal of a double (NAN and INFINITY from math.h)."""
    v = float(v)
    if v != v:
        return "NAN"
    if abs(v) == float("inf"):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    return repr(v)


def _batched(defs: list[tuple[str, str, list[str]]], indent: str) -> list[str]:
    """Scalar statements ordered so that the calls of one libm function at one call depth (no
    call among them depends on another) are one vector call over a small array; used where
    there are no lanes to vectorize over (one case, one stage)."""
    depth: dict[str, int] = {}
    for v, expr, args in defs:
        depth[v] = max((depth.get(a, 0) for a in args), default=0) + expr.startswith("shm_")
    out: list[str] = []
    for d in range(max(depth.values(), default=0) + 1):
        calls: dict[str, list[tuple[str, list[str]]]] = {}
        for v, expr, args in defs:
            if depth[v] == d and expr.startswith("shm_"):
                calls.setdefault(expr.split("(", 1)[0], []).append((v, args))
        for fn, group in calls.items():
            if len(group) == 1:
                v, args = group[0]
                out.append(f"{indent}const double {v} = {fn}({', '.join(args)});")
                continue
            n, na = len(group), len(group[0][1])
            out.append(f"{indent}double {', '.join(v for v, _ in group)};")
            out.append(f"{indent}{{")
            for j in range(na):
                vals = ", ".join(args[j] for _, args in group)
                out.append(f"{indent}  const double a{j}_[{n}] = {{{vals}}};")
            out.append(f"{indent}  double r_[{n}];")
            out.append(f"{indent}  #pragma omp simd")
            call = f"{fn}({', '.join(f'a{j}_[q]' for j in range(na))})"
            out.append(f"{indent}  for (int q = 0; q < {n}; q++) r_[q] = {call};")
            out += [f"{indent}  {v} = r_[{i}];" for i, (v, _) in enumerate(group)]
            out.append(f"{indent}}}")
        out += [
            f"{indent}const double {v} = {expr};"
            for v, expr, _ in defs
            if depth[v] == d and not expr.startswith("shm_")
        ]
    return out


def emit_lane_kernel(
    fn: ca.Function,
    name: str,
    lanes: int,
    ld: str = "L",
    shared_p: bool = False,
) -> LaneKernel:
    """Lane kernel of an SX function f(x, p[, c]) -> out[, pout] with dense vector arguments.

    x varies per lane, p per call of ``NAME_pre`` and c (optional) per call of
    ``NAME_const(c, hc)``; every value is computed at the outermost of these levels its
    arguments allow. ld: C expression of the lanes' leading dimension (array ``a`` holds entry i
    of lane l at ``a[i*ld + l]``). shared_p: p and c are single vectors shared by all lanes
    (``NAME_pre(p, hc, hp, pout)`` runs once per evaluation and writes the second output pout,
    which must not depend on x); otherwise p holds one vector per lane (``NAME_pre(p, hp)``
    loops over the lanes) and f has two inputs and one output.
    """
    if not fn.is_a("SXFunction"):
        raise CompileError(f"{fn.name()}: lane kernels need an SX function")
    n_in_ok = (2, 3) if shared_p else (2,)
    if fn.n_in() not in n_in_ok or fn.n_out() not in ((1, 2) if shared_p else (1,)):
        raise CompileError(f"{fn.name()}: expected f(x, p) -> out" + (" (, pout)" * shared_p))
    n_out = fn.nnz_out(0)
    lane = f"*{ld}+l"
    pidx = "" if shared_p else lane
    cur: dict[int, str] = {}  # work slot -> SSA variable
    lev: dict[str, int] = {}  # 2: per lane (x), 1: per pre call (p), 0: per const call (c)
    defs: list[tuple[str, str, list[str]]] = []  # (var, expr, operands)
    outs: list[tuple[int, int, str]] = []  # (output, nonzero, var)
    src = {0: ("x", lane, 2), 1: ("p", pidx, 1), 2: ("c", "", 0)}
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        iin, iout = fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outs.append((iout[0], iout[1], cur[iin[0]]))
            continue
        v = f"v{k}"
        if op == ca.OP_INPUT:
            arr, idx, lv = src[iin[0]]
            expr, args = f"{arr}[{iin[1]}{idx}]", []
        elif op == ca.OP_CONST:
            expr, args, lv = _lit(fn.instruction_constant(k)), [], 0
        elif op in _BIN:
            args = [cur[iin[0]], cur[iin[1]]]
            expr, lv = _BIN[op].format(*args), max(lev[a] for a in args)
        elif op in _UN:
            args = [cur[iin[0]]]
            expr, lv = _UN[op].format(*args), lev[args[0]]
        else:
            raise CompileError(f"{fn.name()}: operation {op} has no lane-kernel form")
        lev[v] = lv
        defs.append((v, expr, args))
        cur[iout[0]] = v
    if any(o == 1 and lev[v] == 2 for o, _, v in outs):
        raise CompileError(f"{fn.name()}: its second output depends on x")

    def needed(level: int) -> list[str]:
        """Values of a level below ``level``, read at ``level`` or by its outputs."""
        used = {a for v, _, args in defs if lev[v] >= level for a in args}
        used |= {v for o, _, v in outs if (o == 0 if level == 2 else True)}
        return [v for v, _, _ in defs if lev[v] < level and v in used]

    hoisted, consts = needed(2), (needed(1) if fn.n_in() == 3 else [])
    pragma = f"#pragma omp simd simdlen({lanes})" if lanes > 1 else ""
    code: list[str] = []
    if fn.n_in() == 3:
        code += [f"static void {name}_const(const double* restrict c, double* restrict hc) {{"]
        code += [f"  const double {v} = {e};" for v, e, _ in defs if lev[v] == 0]
        code += [f"  hc[{i}] = {v};" for i, v in enumerate(consts)] + ["}"]
    if shared_p:
        code += [
            f"static void {name}_pre(const double* restrict p, const double* restrict hc,"
            " double* restrict hp, double* restrict pout) {",
            "  {",
        ]
        code += [f"    const double {v} = hc[{i}];" for i, v in enumerate(consts)]
        low = 1 if fn.n_in() == 3 else 0
    else:
        code += [f"static void {name}_pre(const double* restrict p, double* restrict hp) {{"]
        code += [f"  for (int l = 0; l < {ld}; l++) {{"]
        low = 0
    mid = [t for t in defs if low <= lev[t[0]] < 2]
    code += (
        _batched(mid, "    ") if shared_p else [f"    const double {v} = {e};" for v, e, _ in mid]
    )
    code += [f"    hp[{i}{pidx}] = {v};" for i, v in enumerate(hoisted)]
    code += [f"    pout[{i}] = {v};" for o, i, v in outs if o == 1]
    code += ["  }", "}"]
    code += [
        f"static inline void {name}(const double* restrict x, const double* restrict hp,"
        " double* restrict out) {",
        f"  {pragma}",
        f"  for (int l = 0; l < {lanes}; l++) {{",
    ]
    code += [f"    const double {v} = hp[{i}{pidx}];" for i, v in enumerate(hoisted)]
    top = [t for t in defs if lev[t[0]] == 2]
    code += (
        _batched(top, "    ") if lanes == 1 else [f"    const double {v} = {e};" for v, e, _ in top]
    )
    flops = sum(bool(args) for _, _, args in top)
    calls = sum(e.startswith("shm_") for _, e, _ in top)
    code += [f"    out[{i}{lane}] = {v};" for o, i, v in outs if o == 0]
    written = {i for o, i, _ in outs if o == 0}
    code += [f"    out[{i}{lane}] = 0.0;" for i in range(n_out) if i not in written]
    code += ["  }", "}"]
    return LaneKernel(name, "\n".join(code) + "\n", len(hoisted), n_out, flops, calls, len(consts))


def flop_count(fn: ca.Function) -> int:
    """Arithmetic operations of one evaluation of an SX function (inputs, outputs and constants
    not counted; a library call such as atan counts as one)."""
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
    return sum(fn.instruction_id(k) not in skip for k in range(fn.n_instructions()))
