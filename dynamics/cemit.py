"""C emitter for CasADi SX functions evaluated on many cases at once (SIMD lanes).

CasADi's own code generator writes scalar C for one case on a shared work vector. For the
ensemble simulator the same expression graph is written here as straight-line C over SSA
variables inside a ``#pragma omp simd`` loop over L lanes (cases), data in struct-of-arrays
layout ``a[i*L + l]``: the compiler then evaluates L cases per instruction in vector registers
(AVX2/AVX-512 with ``-march=native``; transcendental functions from glibc's libmvec). Sub-
expressions that depend on the parameters only (not on the state) are split off into a
separate function evaluated once per case, not at every right-hand-side call; that changes no
arithmetic, only where it is done.

The operation set is CasADi's; an operation not in :data:`_OPS` raises :class:`CompileError`.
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
    """C text of one function on L lanes: ``NAME_pre(p, hp)`` and ``NAME(x, hp, out)``.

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


def _lit(v: float) -> str:
    return (
        repr(float(v))
        if v == v and abs(v) != float("inf")
        else f"({v!r})".replace("inf", "INFINITY")
    )


def emit_lane_kernel(fn: ca.Function, name: str, lanes: int) -> LaneKernel:
    """Lane kernel of an SX function f(x, p) -> (out,) with dense vector input and output."""
    if not fn.is_a("SXFunction"):
        raise CompileError(f"{fn.name()}: lane kernels need an SX function")
    if fn.n_in() != 2 or fn.n_out() != 1:
        raise CompileError(f"{fn.name()}: expected f(x, p) -> out")
    n_out = fn.nnz_out(0)
    cur: dict[int, str] = {}  # work slot -> SSA variable
    ponly: dict[str, bool] = {}
    defs: list[tuple[str, str, list[str]]] = []  # (var, expr, operands)
    outs: list[tuple[int, str]] = []
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        iin, iout = fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outs.append((iout[1], cur[iin[0]]))
            continue
        v = f"v{k}"
        if op == ca.OP_INPUT:
            src = "x" if iin[0] == 0 else "p"
            expr, args, po = f"{src}[{iin[1]}*L+l]", [], iin[0] == 1
        elif op == ca.OP_CONST:
            expr, args, po = _lit(fn.instruction_constant(k)), [], True
        elif op in _BIN:
            args = [cur[iin[0]], cur[iin[1]]]
            expr, po = _BIN[op].format(*args), all(ponly[a] for a in args)
        elif op in _UN:
            args = [cur[iin[0]]]
            expr, po = _UN[op].format(*args), ponly[args[0]]
        else:
            raise CompileError(f"{fn.name()}: operation {op} has no lane-kernel form")
        ponly[v] = po
        defs.append((v, expr, args))
        cur[iout[0]] = v
    # hoisted: parameter-only values read by state-dependent code or by an output
    used_by_x = {a for v, _, args in defs if not ponly[v] for a in args}
    hoisted = [v for v, _, _ in defs if ponly[v] and (v in used_by_x)]
    hoisted += [v for _, v in outs if ponly[v] and v not in hoisted]
    hidx = {v: i for i, v in enumerate(hoisted)}
    pragma = f"#pragma omp simd simdlen({lanes})" if lanes > 1 else ""
    pre = [f"static void {name}_pre(const double* restrict p, double* restrict hp) {{"]
    pre += ["  for (int l = 0; l < L; l++) {"]
    for v, expr, _ in defs:
        if ponly[v]:
            pre.append(f"    const double {v} = {expr};")
    pre += [f"    hp[{i}*L+l] = {v};" for i, v in enumerate(hoisted)]
    pre += ["  }", "}"]
    body = [
        f"static inline void {name}(const double* restrict x, const double* restrict hp,"
        " double* restrict out) {",
        f"  {pragma}",
        "  for (int l = 0; l < L; l++) {",
    ]
    body += [f"    const double {v} = hp[{i}*L+l];" for v, i in hidx.items()]
    flops = calls = 0
    for v, expr, args in defs:
        if not ponly[v]:
            body.append(f"    const double {v} = {expr};")
            if args:
                flops += 1
                calls += expr.startswith("shm_")
    body += [f"    out[{i}*L+l] = {v};" for i, v in outs]
    written = {i for i, _ in outs}
    body += [f"    out[{i}*L+l] = 0.0;" for i in range(n_out) if i not in written]
    body += ["  }", "}"]
    return LaneKernel(name, "\n".join(pre + body) + "\n", len(hoisted), n_out, flops, calls)


def flop_count(fn: ca.Function) -> int:
    """Arithmetic operations of one evaluation of an SX function (inputs, outputs and constants
    not counted; a library call such as atan counts as one)."""
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
    return sum(fn.instruction_id(k) not in skip for k in range(fn.n_instructions()))
