"""Unregistered analytic test systems built on the Model class (no vehicle metadata)."""

from __future__ import annotations

import numpy as np

from dynamics import Model, ParamSpec


def planar_model(
    name: str,
    title: str,
    params: tuple[ParamSpec, ...],
    equations,
    states: tuple[str, str] = ("x", "y"),
    **extra,
) -> Model:
    """A 2-state Model: outputs and "wheels" are the two states, excitation (a, 0), no state
    bounds unless given."""
    extra.setdefault("state_bounds", None)
    return flow_model(name, title, params, equations, states, wheels=states, **extra)


def flow_model(
    name: str,
    title: str,
    params: tuple[ParamSpec, ...],
    equations,
    states: tuple[str, ...],
    **extra,
) -> Model:
    """An n-state Model: every state is an output, the first state the one "wheel", excitation
    (a, 0, ..., 0), state bounds 100 (SI) per state."""
    n = len(states)
    fields = dict(
        name=name,
        title=title,
        description="analytic test system",
        params=params,
        state_names=states,
        equations=equations,
        output_names=states,
        outputs=lambda x, p, v, xd: [x[i] for i in range(n)],
        wheels=states[:1],
        axles={},
        adhesion_params=(),
        excitation=lambda a, ps: np.array([a] + [0.0] * (n - 1)),
        friction_params=(),
        state_bounds=(100.0,) * n,
    )
    fields.update(extra)
    return Model(**fields)


def fold_tip_model() -> Model:
    """Polar normal form with a fold-of-cycles tip manifold known in closed form.

    ṙ = r(λ + 2r² − r⁴), θ̇ = ω, λ = φ(a) − 1 − (v − 2)², φ(a) = p0 + p1 a1 + p2 a2 + p3 |a|².
    Cycles r² = 1 ± sqrt(1 + λ); folds of cycles (r = 1, period 2π/ω) where φ(a) = (v − 2)²,
    so the fold curve in (v, a1) is a parabola whose tip (v = 2) lies on φ(a) = 0. x = 0 is
    stable while λ < 0: attractors coexist where 0 < φ(a) − (v − 2)² < 1. Over speeds [2.5, 4]
    the boundary is the edge fold φ(a) = 0.25 at v = 2.5 instead. Design variable: p0.
    """

    def eq(x, p, v):
        r2 = x[0] ** 2 + x[1] ** 2
        a1, a2 = p["a1"], p["a2"]
        phi = p["p0"] + p["p1"] * a1 + p["p2"] * a2 + p["p3"] * (a1**2 + a2**2)
        g = phi - 1.0 - (v - 2.0) ** 2 + 2.0 * r2 - r2**2
        om = p["om"]
        return [g * x[0] - om * x[1], om * x[0] + g * x[1]]

    params = (
        ParamSpec("om", "rad/s", 2 * np.pi, 0.1, 100.0, "frequency"),
        ParamSpec("a1", "-", 0.0, -10.0, 10.0, "uncertain parameter 1"),
        ParamSpec("a2", "-", 0.0, -10.0, 10.0, "uncertain parameter 2"),
        ParamSpec("p0", "-", 0.0, -5.0, 5.0, "offset of phi (design)"),
        ParamSpec("p1", "-", 1.0, -5.0, 5.0, "phi per a1"),
        ParamSpec("p2", "-", 0.5, -5.0, 5.0, "phi per a2"),
        ParamSpec("p3", "-", 0.0, -5.0, 5.0, "phi per |a|^2"),
    )
    return planar_model(
        "test_fold_tip",
        "fold-of-cycles tip manifold",
        params,
        eq,
        state_bounds=(100.0, 100.0),
        design_variables=("p0",),
        design_bounds={"p0": (-2.0, 1.0)},
    )
