"""Model registry and discovery through the ``shimmy.models`` entry-point group.

Built-in models and models installed by other packages are found the same way: each entry point
of the group names a :class:`~dynamics.model.Model` or a zero-argument callable returning one,
and its name must equal the model's name. A package declares it in its ``pyproject.toml``::

    [project.entry-points."shimmy.models"]
    towed_wheel = "shimmy_towed_wheel:MODEL"

Discovery runs once, on the first :func:`get_model` or :func:`list_models`. Every model passes
the structural checks of the model contract (:func:`dynamics.contract.require_contract`) before
it is registered. An entry point that fails to import, returns something else, or breaks the
contract is skipped and reported by :func:`broken_models` (name, source and reason): a broken
plug-in never breaks the tool.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points

from .contract import require_contract
from .errors import ModelContractError, ModelNotFoundError
from .model import Model

__all__ = [
    "DEFAULT_MODEL",
    "ENTRY_POINT_GROUP",
    "REGISTRY",
    "BrokenModel",
    "broken_models",
    "discover",
    "get_model",
    "list_models",
    "register",
]

#: Entry-point group of the model plug-ins (the built-in models included).
ENTRY_POINT_GROUP = "shimmy.models"
#: Model of commands and calls that name none.
DEFAULT_MODEL = "dual_axle_9dof"
#: Registered models by name.
REGISTRY: dict[str, Model] = {}


@dataclass(frozen=True)
class BrokenModel:
    """An entry point that gave no usable model: its name, source ("module:attr" from
    distribution) and the reason."""

    name: str
    source: str
    reason: str


_BROKEN: list[BrokenModel] = []
_FROM_ENTRY_POINTS: set[str] = set()
_LOCK = threading.RLock()
_DISCOVERED = False


def register(model: Model, replace: bool = False) -> Model:
    """Check ``model`` against the structural contract and add it under its name; return it.

    Registering the same object again is a no-op; another model under a taken name raises
    :class:`ModelContractError` unless ``replace``.
    """
    require_contract(model)
    with _LOCK:
        old = REGISTRY.get(model.name)
        if old is not None and old is not model and not replace:
            raise ModelContractError(
                model.name, [f"rule 1 (name): the name {model.name!r} is already registered"]
            )
        REGISTRY[model.name] = model
    return model


def _source(ep: EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    return f"{ep.value} from {dist.name} {dist.version}" if dist is not None else ep.value


def _load(ep: EntryPoint) -> Model:
    obj = ep.load()
    model = obj if isinstance(obj, Model) else obj() if callable(obj) else obj
    if not isinstance(model, Model):
        raise TypeError(f"entry point gives {type(model).__name__}, not a dynamics.Model")
    if model.name != ep.name:
        raise ModelContractError(
            model.name, [f"rule 1 (name): entry point {ep.name!r} gives model {model.name!r}"]
        )
    return model


def discover(reload: bool = False) -> None:
    """Load every entry point of :data:`ENTRY_POINT_GROUP` once; ``reload`` forgets the models
    found before (not those registered by :func:`register` calls) and scans again."""
    global _DISCOVERED
    with _LOCK:
        if _DISCOVERED and not reload:
            return
        for name in _FROM_ENTRY_POINTS:
            REGISTRY.pop(name, None)
        _FROM_ENTRY_POINTS.clear()
        _BROKEN.clear()
        for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
            try:
                register(_load(ep))
                _FROM_ENTRY_POINTS.add(ep.name)
            except Exception as exc:  # noqa: BLE001 - a plug-in's failure is data, not a crash
                _BROKEN.append(BrokenModel(ep.name, _source(ep), f"{type(exc).__name__}: {exc}"))
        _DISCOVERED = True


def broken_models() -> list[BrokenModel]:
    """Entry points skipped by discovery, with the reason (empty when all loaded)."""
    discover()
    return list(_BROKEN)


def get_model(name: str = DEFAULT_MODEL) -> Model:
    """The registered model ``name``; raises :class:`ModelNotFoundError` (with the reason when
    the model's plug-in is broken)."""
    discover()
    try:
        return REGISTRY[name]
    except KeyError:
        pass
    for b in _BROKEN:
        if b.name == name:
            raise ModelNotFoundError(f"model {name!r} could not be loaded: {b.reason}") from None
    hint = (
        ""
        if REGISTRY
        else f" (no models in entry-point group {ENTRY_POINT_GROUP}: pip install -e .)"
    )
    raise ModelNotFoundError(
        f"unknown model {name!r}; available: {', '.join(sorted(REGISTRY))}{hint}"
    ) from None


def list_models() -> list[str]:
    """Names of the registered models, sorted."""
    discover()
    return sorted(REGISTRY)
