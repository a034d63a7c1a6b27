"""Built-in models; importing this package registers them."""

from . import dual_axle_9dof  # noqa: F401
