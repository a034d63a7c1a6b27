"""Parameter matching: calibrate a model to measured shimmy, with honest uncertainty.

Data rows (:mod:`.data`: amplitudes, periods/frequencies, fold speeds, protocol-level
quantities) are matched by the model's own machinery, one row family per kind of quantity
(:mod:`.rows`: periodic orbits reached by the excitation, folds of cycles from the LPC system,
the sweep protocol's intervals and swings), with exact derivatives where the machinery gives
them; :mod:`.residuals` assembles them. :mod:`.solver`: Gauss–Newton / Levenberg–Marquardt
(scipy least_squares, trf, bounds in log space) with a Sobol multistart. :mod:`.confidence`:
Wald and profile-likelihood intervals, correlation, identifiability, goodness of fit.
:mod:`.result`: the result and its JSON. Knows nothing of HTTP.

Entry points: :func:`calibrate`, :func:`parse_csv` / :func:`parse_rows`,
:func:`uncertainty_box` (the 95 % box for the robust design).
"""

from .data import QUANTITIES, CalibrationData, DataError, Row, parse_csv, parse_rows
from .fit import calibrate, prepare, uncertainty_box
from .result import CalibrationResult, ParameterFit
from .settings import DEFAULT_SETTINGS, PROFILE_THRESHOLD, CalibrationSettings
from .space import FitSetupError, FitSpace, build_fit_space

__all__ = [
    "QUANTITIES",
    "CalibrationData",
    "CalibrationResult",
    "CalibrationSettings",
    "DEFAULT_SETTINGS",
    "DataError",
    "FitSetupError",
    "FitSpace",
    "PROFILE_THRESHOLD",
    "ParameterFit",
    "Row",
    "build_fit_space",
    "calibrate",
    "parse_csv",
    "parse_rows",
    "prepare",
    "uncertainty_box",
]
