"""The OpenAPI document of the service: title, description, tags, and what is added after
FastAPI generated it (the result dataclasses' descriptions, units and examples from their
fields, JSON error bodies on the event stream route, the event stream's own schema)."""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from .kind_registry import KindRegistry
from .schemas import MAX_CASES
from .schemas.results import publish_results

__all__ = ["TITLE", "TAGS", "description", "install_openapi"]

TITLE = "Shimmy design service"

TAGS = [
    {"name": "models", "description": "Models, their parameters (units, ranges) and presets."},
    {"name": "sweeps", "description": "Speed sweeps (amplitude vs speed)."},
    {"name": "analyses", "description": "Stability reports (bifurcation analysis)."},
    {"name": "recommendations", "description": "Design recommendations (optimizer)."},
    {"name": "calibrations", "description": "Parameter matching: calibration to measurements."},
    {"name": "exports", "description": "The model as an FMI 2.0 FMU for other tools."},
    {"name": "jobs", "description": "Long computations: status, progress, results."},
    {"name": "health", "description": "Liveness and readiness."},
]


def description(kinds: KindRegistry, sync_limits: dict[str, int]) -> str:
    """The API description: units at the edge, and per kind synchronous or job."""
    lines = "\n".join(
        f"* `{k.path}` ({k.name}): "
        + (
            "always a job (202)."
            if k.always_job
            else f"synchronous (200) up to {sync_limits[k.name]} {k.cost_unit}, else a job (202)."
        )
        for k in kinds
    )
    return (
        "Shimmy (steering oscillation) analysis and steering design for vehicle engineers."
        "\n\nUnits at the edge: speeds in km/h, angles in degrees (parameters with an angle "
        "unit carry the suffix `_deg`, e.g. `caster_deg`), everything else SI. Parameter "
        "names, units, defaults and ranges: `GET /v1/models`.\n\nSynchronous or job:\n"
        f"{lines}\n\nAny request with the header `Prefer: respond-async` is queued as a "
        "job. A job answers `202 Accepted` with `Location: /v1/jobs/{id}`; follow it with "
        "`GET /v1/jobs/{id}/events` (server-sent events, resumable with `Last-Event-ID`) "
        "and fetch `GET /v1/jobs/{id}/result`. Jobs survive server restarts; a job that was "
        "running when the server stopped is `interrupted` and can be run again with "
        f"`POST /v1/jobs/{{id}}/resubmit`. Work cap: {MAX_CASES} cases per request."
    )


def _json_errors(schema: dict) -> None:
    """Error bodies are JSON on every route, also on the event stream route."""
    for ops in schema.get("paths", {}).values():
        for op in ops.values():
            for code, resp in op.get("responses", {}).items():
                content = resp.get("content", {})
                if code[:1] in "45" and "text/event-stream" in content:
                    content["application/json"] = content.pop("text/event-stream")


#: What each line of a server-sent event carries (itemSchema of text/event-stream): its
#: description and an example (None: none).
_SSE_FIELDS = {
    "data": ("The event's data: a JobEvent as JSON (see contentSchema).", None),
    "event": ("Event type: 'state' (a state change) or 'progress'.", "progress"),
    "id": (
        "Per-job sequence number of the event as a decimal string; send it back as "
        "Last-Event-ID (or ?after=) to resume after it.",
        "7",
    ),
    "retry": ("Reconnection delay the server asks for (ms).", 3000),
}


def _event_stream(schema: dict) -> None:
    """Declare the event stream route's 200 answer: media type text/event-stream, a string
    body (for generators that read it whole) and the schema of each event (itemSchema, with
    the JobEvent as the data's contentSchema)."""
    for ops in schema.get("paths", {}).values():
        for op in ops.values():
            content = op.get("responses", {}).get("200", {}).get("content", {})
            stream = content.get("text/event-stream")
            if stream is None or "itemSchema" not in stream:
                continue
            op["responses"]["200"]["description"] = (
                "A stream of server-sent events (text/event-stream), one per state change or "
                "progress report; each event's data is a JobEvent (JSON)."
            )
            stream["schema"] = {
                "type": "string",
                "description": (
                    "The event stream as text: blocks of 'event: TYPE', 'id: SEQ', "
                    "'data: JSON of a JobEvent' lines separated by blank lines; lines starting "
                    "with ':' are keep-alive comments."
                ),
            }
            item = stream["itemSchema"]
            item["description"] = "One server-sent event."
            for name, (text, example) in _SSE_FIELDS.items():
                if name in item.get("properties", {}):
                    item["properties"][name]["description"] = text
                    if example is not None:
                        item["properties"][name]["examples"] = [example]


def install_openapi(app: FastAPI, kinds: KindRegistry) -> None:
    """Replace ``app.openapi`` by the generator of the document above (cached per app)."""

    def openapi() -> dict:
        if app.openapi_schema is None:
            schema = get_openapi(
                title=app.title,
                version=app.version,
                description=app.description,
                routes=app.routes,
                tags=app.openapi_tags,
                separate_input_output_schemas=False,
            )
            publish_results(schema, [k.result_schema for k in kinds])
            _json_errors(schema)
            _event_stream(schema)
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
