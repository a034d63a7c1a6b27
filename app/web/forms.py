"""The page's template context: the models (from the service's ``GET /v1/models``), the run
controls (from its OpenAPI request schemas) and what the browser script needs from the server
(route paths, terminal job states), never from lists of its own.

Parts: :mod:`.fields` (inputs with the API's constraints), :mod:`.model_view` (models,
parameter groups, adhesion cases), :mod:`.controls` (speed grid, excitations, goals).
"""

from __future__ import annotations

from typing import Any

from .controls import build_run_controls
from .model_view import model_view

__all__ = ["build_page"]


def build_page(
    catalogue: dict, doc: dict, api: dict[str, Any], selected: str | None = None
) -> dict[str, Any]:
    """Template context. catalogue: body of GET /v1/models; doc: the OpenAPI document; api:
    route paths and job states for the script (``api["kinds"]``: kind -> POST path)."""
    models = [model_view(m) for m in catalogue["models"]]
    names = [m.name for m in models]
    if selected not in names:
        selected = names[0] if names else None
    # the run controls do not depend on the model in the schema: those of the selected model
    controls = build_run_controls(doc, selected, api["kinds"]) if selected else None
    return {
        "models": models,
        "selected": selected,
        "controls": controls,
        "limits": catalogue.get("limits", {}),
        "api": api,
        "script_models": {m.name: m.script_data() for m in models},
    }
