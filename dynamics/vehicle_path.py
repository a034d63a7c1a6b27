"""Vehicle path reconstruction for models that declare ``Model.vehicle_path``.

From one simulated run, the yaw angle ψ = ∫ r dt and the lateral offset Y = ∫ (v_y + v ψ) dt of
the vehicle body (small angles, X = v t) give the serpentine path of a shimmying vehicle. The
model names its lateral-velocity (m/s) and yaw-rate (rad/s) states in
:class:`~dynamics.model.VehiclePathStates`; nothing else about the model is assumed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ParameterError
from .model import Model
from .params import ParamSet
from .units import KMH

__all__ = ["SerpentinePath", "serpentine_path", "plot_serpentine"]


@dataclass
class SerpentinePath:
    """Vehicle path of one run (SI): t (s), X = v t (m), Y (m), psi (rad), states (k, nx)."""

    t: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    psi: np.ndarray
    states: np.ndarray
    speed_ms: float
    message: str


def _cumtrapz(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Cumulative trapezoid integral starting at 0 (vectorised)."""
    inc = 0.5 * (y[1:] + y[:-1]) * np.diff(t)
    return np.concatenate([[0.0], np.cumsum(inc)])


def serpentine_path(
    model: Model,
    ps: ParamSet,
    speed_ms: float,
    excitation_rad: float,
    t_end: float,
    dt: float = 1e-3,
    record_every: int = 5,
) -> SerpentinePath:
    """Simulate from the model's excitation and integrate ψ' = r, Y' = v_y + v ψ.

    speed_ms: forward speed (m/s); excitation_rad: initial kingpin angle (rad); t_end (s).
    Raises ParameterError if the model declares no vehicle path.
    """
    from .simulate import trajectory

    if model.vehicle_path is None:
        raise ParameterError("model", f"{model.name} declares no vehicle path (vehicle_path)")
    x0 = model.excite(excitation_rad, ps)
    t, xs, msg = trajectory(model, x0, model.pvec(ps, speed_ms), t_end, dt, record_every)
    vy = xs[:, model.state_index(model.vehicle_path.lateral_velocity)]
    r = xs[:, model.state_index(model.vehicle_path.yaw_rate)]
    psi = _cumtrapz(r, t)
    Y = _cumtrapz(vy + speed_ms * psi, t)
    return SerpentinePath(t, speed_ms * t, Y, psi, xs, float(speed_ms), msg)


def plot_serpentine(result: SerpentinePath, path: str | Path) -> Path:
    """Figure: lateral offset Y (mm) vs distance X (m) and yaw angle ψ (deg) vs time (s)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6))
    ax1.plot(result.X, result.Y * 1e3, lw=0.8)
    ax1.set_xlabel("distance X (m)")
    ax1.set_ylabel("lateral offset Y (mm)")
    ax1.set_title(f"path at {result.speed_ms / KMH:.1f} km/h", fontsize=10)
    ax1.grid(alpha=0.3)
    ax2.plot(result.t, np.degrees(result.psi), lw=0.8, color="C1")
    ax2.set_xlabel("time t (s)")
    ax2.set_ylabel("yaw angle ψ (deg)")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
