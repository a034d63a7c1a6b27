"""The service's routers, one module per resource: models, jobs, job kinds (POST routes
generated from the kind registry) and health. The web form's router is :mod:`app.web.routes`."""

from . import calibrations, health, jobs, kinds, models

__all__ = ["models", "jobs", "kinds", "health", "calibrations"]
