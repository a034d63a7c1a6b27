"""Linear stability of straight running: the one core for eigenvalues, Hopf points, first
Lyapunov coefficients, the equilibrium curve and the margin.

* :mod:`.core` — friction treatment, Jacobian at x = 0, eigen-pair equations and tracking,
  spectra, the margin (the single definition, used by the optimizer too);
* :mod:`.hopf` — Hopf points refined by Newton, classified by l1;
* :mod:`.lyapunov` — the first Lyapunov coefficient (Kuznetsov's conventions);
* :mod:`.equilibrium` — the equilibrium curve and its Hopf list from one call.
"""

from .core import (
    FRICTION_MODES,
    MARGIN_TOL,
    NO_SHIMMY_MODE,
    OMEGA_MIN,
    HopfMargin,
    eigenpair_residual,
    eigenvalues,
    exclude_friction,
    hopf_margin,
    match_eigenvalues,
    parameter_vector,
    rest_jacobian,
    rest_jacobian_expr,
    shimmy_abscissa,
    spectral_abscissa,
    stacked_eigvals,
)
from .equilibrium import HOPF_V_MIN, EquilibriumStability, equilibrium_stability
from .hopf import HopfPoint, find_hopf_points, small_cycle_amplitude
from .lyapunov import first_lyapunov_coefficient

__all__ = [
    "FRICTION_MODES",
    "HOPF_V_MIN",
    "MARGIN_TOL",
    "NO_SHIMMY_MODE",
    "OMEGA_MIN",
    "EquilibriumStability",
    "HopfMargin",
    "HopfPoint",
    "eigenpair_residual",
    "eigenvalues",
    "equilibrium_stability",
    "exclude_friction",
    "find_hopf_points",
    "first_lyapunov_coefficient",
    "hopf_margin",
    "match_eigenvalues",
    "parameter_vector",
    "rest_jacobian",
    "rest_jacobian_expr",
    "shimmy_abscissa",
    "small_cycle_amplitude",
    "spectral_abscissa",
    "stacked_eigvals",
]
