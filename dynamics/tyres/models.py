"""Where a reduced tyre goes in each model: the load it is reduced at, the parameters it sets
(the force law ``mf_a1..mf_a8``, ``mf_C``, the relaxation length and the pneumatic trail) and
its application to a parameter set (:func:`apply_tyre`). The reduction itself, with every
formula, is :mod:`.reduction`."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from ..errors import ParameterError
from ..params import ParamSet
from .reduction import ReducedTyre, reduce_tyre
from .tir import TirError, TirFile

__all__ = [
    "MODEL_TYRES",
    "PARAMETER_OF",
    "TyreSlots",
    "apply_tyre",
    "model_load",
    "tyre_parameters",
]

#: The model parameters each reduced value becomes ({slot}: that model's slot name).
PARAMETER_OF: dict[str, str] = {
    "C": "mf_C",
    "D": "mf_a1, mf_a2",
    "E": "mf_a6, mf_a7, mf_a8",
    "Kyα": "mf_a3, mf_a4, mf_a5",
    "B": "(from mf_a1..mf_a5, mf_C)",
    "σ": "{sigma}",
    "Dt0": "{trail}",
}


@dataclass(frozen=True)
class TyreSlots:
    """Where a reduced tyre goes in one model. load: the model's vertical load per front tyre
    (N) from its SI parameter values; load_text says how it is computed; sigma / trail: the
    parameters that take σ and Dt0; follow: (parameter, leader) pairs kept in their ratio to
    the leader (the 7-DOF rear cornering stiffness)."""

    load: Callable[[Mapping[str, float]], float]
    load_text: str
    sigma: str
    trail: str
    follow: tuple[tuple[str, str], ...] = ()


#: The tyre parameters of each model that has a magic-formula tyre.
MODEL_TYRES: dict[str, TyreSlots] = {
    "dual_axle_9dof": TyreSlots(lambda p: p["Fz"], "Fz", "sigma", "e"),
    "whole_vehicle_7dof": TyreSlots(
        lambda p: p["m"] * p["g"] * p["b"] / (2.0 * (p["a"] + p["b"])),
        "F_z0 = m·g·b/(2(a+b))",
        "sigma",
        "t_p",
        (("mf_a3_rear", "mf_a3"),),
    ),
}


def model_load(model_name: str, values: Mapping[str, float]) -> float:
    """The vertical load per front tyre (N) at which a model's tyre is reduced."""
    return float(_slots(model_name).load(values))


def _slots(model_name: str) -> TyreSlots:
    if model_name not in MODEL_TYRES:
        raise ParameterError(
            "tyre", f"model {model_name!r} takes no tyre file (models: {', '.join(MODEL_TYRES)})"
        )
    return MODEL_TYRES[model_name]


def apply_tyre(
    model_name: str, ps: ParamSet, tir: TirFile, keep: Iterable[str] = ()
) -> tuple[ParamSet, ReducedTyre]:
    """A copy of ``ps`` with the tyre of ``tir`` reduced at the model's load: its force law
    (mf_a1..mf_a8, mf_C), relaxation length and pneumatic trail (:data:`MODEL_TYRES`); every
    other parameter, and those named in ``keep`` (edge or SI names, e.g. given with ``--set``),
    keep their values. Raises TirError when a reduced value lies outside the model's range."""
    red = reduce_tyre(tir, model_load(model_name, ps.values))
    new = ps.copy()
    kept = {new.resolve(k)[0].name for k in keep}
    for name, value in tyre_parameters(model_name, ps, red).items():
        if name in kept:
            continue
        try:
            new.update({name: value})
        except ParameterError as exc:
            raise TirError(
                tir.source, None, name, f"reduced value outside the model's range: {exc.reason}"
            ) from None
    return new, red


def tyre_parameters(model_name: str, ps: ParamSet, red: ReducedTyre) -> dict[str, float]:
    """The SI values a reduced tyre gives a model's parameters (:data:`MODEL_TYRES`): the
    force law, σ and Dt0 when the file gives them, the followers in their ratio in ``ps``."""
    slots = _slots(model_name)
    values = dict(red.coefficients)
    if red.sigma is not None:
        values[slots.sigma] = red.sigma
    if red.trail is not None:
        values[slots.trail] = red.trail
    for follower, leader in slots.follow:
        values[follower] = ps.values[follower] / ps.values[leader] * values[leader]
    return values
