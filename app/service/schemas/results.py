"""The result dataclasses of the numerics in the OpenAPI document.

The results are stdlib dataclasses (no pydantic in ``dynamics/`` or ``optimizer/``); FastAPI
derives their structure. Each field documents itself (:func:`dynamics.described.described`):
:func:`publish_results` copies its metadata onto the property, ``description`` as is, ``unit``
as ``x-unit`` and ``example`` as ``examples``, and gives each component the first paragraph of
its class docstring. A few classes are published under the component names generated clients
already know (:data:`PUBLISHED_NAMES`).
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Iterable
from typing import Any

from dynamics.described import DESCRIPTION, EXAMPLE, UNIT

from .common import X_UNIT

__all__ = ["PUBLISHED_NAMES", "result_dataclasses", "publish_results"]

#: Class name -> its component name in the published document.
PUBLISHED_NAMES = {
    "AuditResult": "AuditOut",
    "NominalAudit": "NominalAuditOut",
    "ManifoldNormal": "NormalOut",
    "ParameterFit": "ParameterFitOut",
    "CalibrationResult": "CalibrationResultOut",
    "Correlation": "CorrelationOut",
    "ResidualRow": "ResidualRowOut",
    "MultistartRun": "StartRunOut",
    "MultistartSummary": "MultistartOut",
    "ProfileCurve": "ProfileOut",
    "ModelCurve": "CurveOut",
    "MapAxis": "MapAxisOut",
}


def _walk(tp: Any, seen: set[type]) -> None:
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if tp not in seen:
            seen.add(tp)
            for hint in typing.get_type_hints(tp).values():
                _walk(hint, seen)
        return
    for arg in typing.get_args(tp):
        _walk(arg, seen)
    for f in getattr(tp, "model_fields", {}).values():  # a pydantic model wrapping results
        _walk(f.annotation, seen)


def result_dataclasses(types: Iterable[Any]) -> set[type]:
    """Every dataclass reachable from the given result types."""
    seen: set[type] = set()
    for t in types:
        _walk(t, seen)
    return seen


def _rename(node: Any, refs: dict[str, str]) -> None:
    """Point every ``$ref`` in ``node`` at the renamed components (in place)."""
    if isinstance(node, dict):
        ref = node.get("$ref")
        if isinstance(ref, str) and ref in refs:
            node["$ref"] = refs[ref]
        for v in node.values():
            _rename(v, refs)
    elif isinstance(node, list):
        for v in node:
            _rename(v, refs)


def publish_results(openapi: dict, types: Iterable[Any]) -> None:
    """Describe the result dataclasses' components of ``openapi`` from their fields' metadata,
    under their published names (in place)."""
    comps = openapi.get("components", {}).get("schemas", {})
    prefix = "#/components/schemas/"
    refs = {}
    for old, new in PUBLISHED_NAMES.items():
        if old in comps:
            comps[new] = comps.pop(old)
            comps[new]["title"] = new
            refs[prefix + old] = prefix + new
    _rename(openapi, refs)
    for cls in result_dataclasses(types):
        schema = comps.get(PUBLISHED_NAMES.get(cls.__name__, cls.__name__))
        if schema is None:
            continue
        doc = (cls.__doc__ or "").strip().split("\n\n")[0]
        if doc and not doc.startswith(cls.__name__ + "("):  # not the generated signature
            schema["description"] = " ".join(doc.split())
        props = schema.get("properties", {})
        for f in dataclasses.fields(cls):
            ps = props.get(f.name)
            if ps is None:
                continue
            if DESCRIPTION in f.metadata:
                ps["description"] = f.metadata[DESCRIPTION]
            if UNIT in f.metadata:
                ps[X_UNIT] = f.metadata[UNIT]
            if EXAMPLE in f.metadata:
                ps["examples"] = [f.metadata[EXAMPLE]]
