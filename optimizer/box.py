"""The one scaled-box type of the optimizer: the design space, the uncertain box and the fitted
parameters are each a :class:`ScaledBox`.

A box holds ``dim`` parameters with lo <= x <= hi (SI, shape (dim,)) and scaled coordinates
z = (g(x) − origin) / span (shape (..., dim)), g = ln for the parameters marked ``log``, else
the identity. ``COORDINATES`` says which origin and span:

* ``"unit"``: origin lo, span hi − lo; the box is [0, 1]^dim (the design space,
  :class:`optimizer.space.DesignSpace`);
* ``"centred"``: origin the centre, span the half-widths; the box is [−1, 1]^dim and its
  circumscribing sphere has radius √dim (the uncertain box,
  :class:`optimizer.uncertainty.UncertainBox`);
* ``"natural"``: origin 0, span 1, so z = ln x for a ``log`` parameter and x otherwise (the
  calibration's θ, :class:`optimizer.calibration.space.FitSpace`).

Only natural coordinates read ``log``; in the other two g is the identity.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np

__all__ = ["Coordinates", "ScaledBox"]

Coordinates = Literal["unit", "centred", "natural"]


class ScaledBox:
    """Base of the optimizer's boxes (module docstring). A subclass gives ``lo`` and ``hi``
    (SI, (dim,)), sets ``COORDINATES`` and, for natural coordinates, ``log`` ((dim,) bool)."""

    COORDINATES: ClassVar[Coordinates] = "unit"
    lo: np.ndarray
    hi: np.ndarray
    log: np.ndarray

    @property
    def dim(self) -> int:
        """Number of parameters."""
        return len(self.lo)

    @property
    def width(self) -> np.ndarray:
        """hi − lo (SI, (dim,))."""
        return self.hi - self.lo

    @property
    def centre(self) -> np.ndarray:
        """The centre (lo + hi) / 2 (SI, (dim,))."""
        return 0.5 * (self.lo + self.hi)

    @property
    def half(self) -> np.ndarray:
        """The half-widths (hi − lo) / 2 (SI, (dim,))."""
        return 0.5 * (self.hi - self.lo)

    @property
    def origin(self) -> np.ndarray:
        """The point (in g(x)) where z = 0, (dim,)."""
        if self.COORDINATES == "unit":
            return self.lo
        if self.COORDINATES == "centred":
            return self.centre
        return np.zeros(self.dim)

    @property
    def span(self) -> np.ndarray:
        """The change of g(x) per unit of z, (dim,)."""
        if self.COORDINATES == "unit":
            return self.width
        if self.COORDINATES == "centred":
            return self.half
        return np.ones(self.dim)

    def to_scaled(self, x: np.ndarray) -> np.ndarray:
        """SI values (..., dim) -> scaled coordinates (..., dim)."""
        x = np.asarray(x, dtype=float)
        if self.COORDINATES == "natural":
            x = np.where(self.log, np.log(np.where(self.log, x, 1.0)), x)
        return (x - self.origin) / self.span

    def from_scaled(self, z: np.ndarray) -> np.ndarray:
        """Scaled coordinates (..., dim) -> SI values (..., dim)."""
        x = self.origin + np.asarray(z, dtype=float) * self.span
        if self.COORDINATES == "natural":
            x = np.where(self.log, np.exp(np.where(self.log, x, 0.0)), x)
        return x

    def derivative(self, z: np.ndarray) -> np.ndarray:
        """dx/dz (dim,) of :meth:`from_scaled` at z (dim,): the span, times x for a ``log``
        parameter in natural coordinates."""
        if self.COORDINATES == "natural":
            return np.where(self.log, self.from_scaled(z), 1.0) * self.span
        return self.span

    @property
    def scaled_lo(self) -> np.ndarray:
        """The lower bound in scaled coordinates, (dim,)."""
        return self.to_scaled(self.lo)

    @property
    def scaled_hi(self) -> np.ndarray:
        """The upper bound in scaled coordinates, (dim,)."""
        return self.to_scaled(self.hi)
