"""Central-difference Jacobians, the tests' derivative that owes nothing to CasADi."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["fd_jacobian"]


def fd_jacobian(fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray, h: float) -> np.ndarray:
    """(n_out, n) Jacobian of fun at x (n,) by central differences, step h in x's units.
    Error: h² |f'''| / 6 (truncation) + ε |f| / h (round-off)."""
    cols = [(fun(x + h * e) - fun(x - h * e)) / (2 * h) for e in np.eye(x.size)]
    return np.array(cols).T
