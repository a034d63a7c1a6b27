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
