"""Built-in models; importing this package registers them."""

from . import dual_axle_9dof, whole_vehicle_7dof  # noqa: F401
