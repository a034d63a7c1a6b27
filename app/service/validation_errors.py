"""422 messages in the user's terms: field names as the user sent them, units on ranges, "did you
mean ...?" for unknown names, and a hint for decimal commas.

pydantic reports errors with internal locations (the tags of tagged unions such as
``mu.value`` or ``speeds_kmh.range``), bounds without units and "Extra inputs are not
permitted" for a misspelt name. :func:`explain_errors` rewrites them with the request's published
JSON schema (the OpenAPI document: ``x-unit`` of each field, the names an object accepts), and
:func:`json_error` explains a body that is not JSON.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable
from typing import Any

from dynamics import get_model, list_models

from .schemas import X_UNIT

__all__ = ["UNION_TAGS", "explain_errors", "json_error", "request_schema"]

#: Tags of the request schemas' tagged unions (``mu``: value | per_wheel, ``speeds_kmh``:
#: list | range): pydantic puts them in error locations; the user never wrote them.
UNION_TAGS = frozenset({"value", "per_wheel", "list", "range"})

_DECIMAL_COMMA = re.compile(r"^\s*[-+]?\d+,\d+\s*$")
_BOUNDS = {
    "less_than_equal": "le",
    "less_than": "lt",
    "greater_than_equal": "ge",
    "greater_than": "gt",
}


def _deref(doc: dict, s: Any) -> Any:
    while isinstance(s, dict) and "$ref" in s:
        node: Any = doc
        for part in s["$ref"][2:].split("/"):
            node = node[part]
        s = node
    return s


def request_schema(doc: dict, path: str, method: str) -> dict | None:
    """The JSON schema of the request body of ``method path`` in the OpenAPI document."""
    op = doc.get("paths", {}).get(path, {}).get(method.lower())
    if not op or "requestBody" not in op:
        return None
    return op["requestBody"].get("content", {}).get("application/json", {}).get("schema")


def _variants(doc: dict, s: dict) -> list[dict]:
    for key in ("oneOf", "anyOf"):
        if key in s:
            return [_deref(doc, v) for v in s[key] if _deref(doc, v).get("type") != "null"]
    return [s]


def _pick(doc: dict, s: dict, part: Any, body: Any) -> dict:
    """The union variant of ``s`` that the next location part lives in."""
    vs = _variants(doc, s)
    if len(vs) == 1:
        return vs[0]
    model = body.get("model") if isinstance(body, dict) else None
    for v in vs:
        if v.get("properties", {}).get("model", {}).get("const") == model and model:
            return v
    for v in vs:
        if isinstance(part, int) and v.get("type") == "array":
            return v
        if isinstance(part, str) and part in v.get("properties", {}):
            return v
    return vs[0]


def _walk(doc: dict, root: dict | None, loc: list, body: Any) -> tuple[dict, dict, str]:
    """(schema at loc, schema of its parent object, unit in force) for a cleaned location."""
    s = _deref(doc, root or {})
    parent: dict = {}
    unit = str(s.get(X_UNIT, ""))
    sub = body
    for part in loc:
        s = _pick(doc, s, part, sub)
        unit = str(s.get(X_UNIT, unit))
        parent = s
        if isinstance(part, int):
            s = _deref(doc, s.get("items", {}))
        else:
            s = _deref(doc, s.get("properties", {}).get(part, {}))
        if s:
            s0 = _variants(doc, s)[0] if ("anyOf" in s or "oneOf" in s) else s
            unit = str(s.get(X_UNIT, s0.get(X_UNIT, unit)))
        sub = sub.get(part) if isinstance(sub, dict) else None
    return s, parent, unit


def _suggest(name: str, allowed: Iterable[str], model: str | None) -> str | None:
    """The accepted name closest to ``name``: the edge name of an SI parameter name first."""
    allowed = list(allowed)
    if model in list_models():
        for spec in get_model(model).params:
            if spec.name == name and spec.edge_name in allowed:
                return spec.edge_name
    for suffix in ("_deg", "_kmh"):
        if name + suffix in allowed:
            return name + suffix
    close = difflib.get_close_matches(name, allowed, n=1, cutoff=0.6)
    return close[0] if close else None


def _comma_hint(value: Any) -> str:
    if isinstance(value, str) and _DECIMAL_COMMA.match(value):
        return f"; use a decimal point: {value.strip().replace(',', '.')}, not {value.strip()}"
    return ""


def _message(e: dict, loc: list, doc: dict, root: dict | None, body: Any) -> str:
    msg = str(e.get("msg", ""))
    typ = str(e.get("type", ""))
    schema, parent, unit = _walk(doc, root, loc, body)
    if typ == "extra_forbidden" and loc:
        name = str(loc[-1])
        model = body.get("model") if isinstance(body, dict) else None
        hint = _suggest(name, parent.get("properties", {}), model)
        where = "parameter" if len(loc) > 1 and loc[-2] == "parameters" else "field"
        text = f"unknown {where} {name!r}"
        if hint:
            text += f"; did you mean `{hint}`?"
            if hint.endswith("_deg"):
                text += " (angles are given in degrees at the edge)"
        return text
    if typ in _BOUNDS:
        given = e.get("input")
        if not isinstance(given, (int, float)) or isinstance(given, bool):
            return f"{msg} {unit}".rstrip()
        if unit:
            return f"{msg} {unit} (got {given:g} {unit})"
        return f"{msg} (dimensionless; got {given:g})"
    return msg + _comma_hint(e.get("input"))


def explain_errors(errors: list[dict], doc: dict, root: dict | None, body: Any) -> list[dict]:
    """pydantic errors -> entries {loc, field, msg, type} in the user's terms (see the module)."""
    out = []
    models = set(list_models())
    for e in errors:
        loc = list(e.get("loc", ()))
        head = loc[:1] if loc and loc[0] in ("body", "query", "path", "header") else []
        rest = loc[len(head) :]
        if head == ["body"] and rest and rest[0] in models:
            rest = rest[1:]  # the discriminator's tag (the model name)
        if e.get("type") in ("union_tag_not_found", "union_tag_invalid") and "ctx" in e:
            disc = str(e["ctx"].get("discriminator", "")).strip("'")
            if disc:
                rest = [*rest, disc]
        rest = [p for p in rest if p not in UNION_TAGS]
        msg = _message(e, rest, doc, root, body) if head == ["body"] else str(e.get("msg", ""))
        field = ".".join(str(p) for p in rest) or (head[0] if head else "")
        out.append({"loc": [*head, *rest], "field": field, "msg": msg, "type": str(e["type"])})
    return out


def json_error(raw: bytes, position: int | None, reason: str) -> dict:
    """The entry of a body that is not JSON: where (line, column), why, and a decimal-comma
    hint when the error sits at digit,digit."""
    text = raw.decode("utf-8", errors="replace")
    pos = max(0, min(len(text), position if position is not None else len(text)))
    line = text.count("\n", 0, pos) + 1
    col = pos - (text.rfind("\n", 0, pos) + 1) + 1
    msg = f"the body is not valid JSON: {reason or 'decode error'} at line {line}, column {col}"
    before = text[:pos].rstrip()
    after = re.match(r"\d+", text[pos:])
    lead = re.search(r"[-+]?\d+$", before[:-1]) if before.endswith(",") else None
    if after and lead:  # "mu": 0,6 -> the parser wanted a name after the comma
        num = f"{lead.group(0)}.{after.group(0)}"
        msg += f"; a decimal comma? JSON numbers take a decimal point: {num}"
    return {"loc": ["body"], "field": "body", "msg": msg, "type": "json_invalid"}
