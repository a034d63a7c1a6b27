"""The engineers' web form: server-rendered Jinja2 page at ``/`` plus local static assets.

``create_app`` includes :data:`router` outside the OpenAPI schema. The form is generated from
the service's own ``GET /v1/models`` (parameters: name, unit, default, range, group) and the
request schemas of its OpenAPI document (speed grid, excitations, optimizer goals), so it has no
second list of parameters or ranges.
"""

from .routes import router

__all__ = ["router"]
