"""Regenerate the synthetic test-track logs of this folder from the project's own model.

    python examples/measurements/make_logs.py

Writes ``synthetic_M60.mf4`` (ASAM MDF 4.10), ``synthetic_M60.csv`` (the logger's CSV export)
and ``truth.json`` (the parameters, offsets, noise and, per hold, the sweep protocol's settled
amplitudes). The model is ``dual_axle_9dof`` with M = 60 N·m (its default is 52.5), μ = 0.8,
every other parameter the default; holds: :data:`optimizer.calibration.measurement.synthetic.
DEFAULT_HOLDS`; 200 Hz; noise 0.02° and 0.1 km/h (seed 0); offsets 0.35, −0.2, 0.15, −0.3°.
"""

from __future__ import annotations

import json
from pathlib import Path

from dynamics import get_model
from optimizer.calibration.measurement.synthetic import make_log, write_csv, write_mf4

HERE = Path(__file__).resolve().parent
TRUTH_M = 60.0


def main() -> None:
    model = get_model("dual_axle_9dof")
    log = make_log(model, model.param_set({"M": TRUTH_M}))
    note = f"synthetic log of dual_axle_9dof at M = {TRUTH_M:g} N·m, mu 0.8 (truth.json)"
    write_mf4(log, HERE / "synthetic_M60.mf4", comment=note)
    write_csv(log, HERE / "synthetic_M60.csv", header=[note])
    truth = {
        "model": model.name,
        "M": TRUTH_M,
        "mu": log.mu,
        "rate_hz": 200.0,
        "noise_deg": 0.02,
        "noise_kmh": 0.1,
        "offsets_deg": log.offsets_deg,
        "channels": {"speed": "VehSpd", **dict(zip(model.wheels, list(log.columns())[1:]))},
        "holds": log.truth,
    }
    (HERE / "truth.json").write_text(json.dumps(truth, indent=1) + "\n")


if __name__ == "__main__":
    main()
