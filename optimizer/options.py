"""Options of :func:`optimizer.recommend` with their defaults and validation."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields

from dynamics.described import described
from dynamics.errors import ParameterError

from .errors import OptionError
from .evaluate import REFINE, SAMPLING, VERIFY, Fidelity

__all__ = [
    "RecommendOptions",
    "PRIORITY_NAMES",
    "OPERATING_RANGE_KMH",
    "check_speeds",
    "make_options",
]

#: Default operating speed range (lo, hi) of a recommendation, km/h: the papers' sweep range.
#: The one default of every door (CLI ``--speeds``, the API's ``speeds_kmh``, the form).
OPERATING_RANGE_KMH = (5.0, 100.0)

#: The three goals that ``priorities`` orders.
PRIORITY_NAMES = ("shimmy", "margin", "closeness")


def check_speeds(speeds_kmh: Sequence[float]) -> tuple[float, float]:
    """The operating speed range (lo, hi) in km/h, checked: 0 < lo < hi <= 400
    (ParameterError("speeds_kmh") otherwise)."""
    try:
        lo, hi = (float(v) for v in speeds_kmh)
    except (TypeError, ValueError):
        raise ParameterError("speeds_kmh", f"give (lo, hi) in km/h, got {speeds_kmh!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi <= 400.0):
        raise ParameterError("speeds_kmh", f"need 0 < lo < hi <= 400 km/h, got {lo:g}, {hi:g}")
    return lo, hi


@dataclass
class RecommendOptions:
    """Goals, weights and budgets of a recommendation (edge units).

    Goals: amplitude_limit_deg (max steady kingpin amplitude allowed), min_caster_deg (smallest
    caster an engineer accepts; a hard bound of every returned design), margin_required (ε, 1/s:
    every friction-excluded shimmy mode has Re λ <= −ε) over the operating speeds extended by
    margin_extend_kmh (Δv) on both sides, priorities (order of "shimmy", "margin",
    "closeness"; goals before "closeness" are hard where the box allows them), weights
    ({edge name: weight} of the relative change from nominal, default 1).
    Defaults: 1 deg amplitude (a born cycle has several degrees, so this means "no shimmy");
    0.75 deg minimum caster (below it the self-aligning moment of caster is small; set your own);
    ε = 0.05 1/s (a shimmy mode decays with a time constant of at most 20 s) over 5 km/h beyond
    the operating range.
    Budgets: n_samples (Sobol designs), margin_path (IPOPT closest designs at intermediate
    margins, used as guided samples), line_endpoints (segments of the line search),
    line_rounds, polish_rounds, polish_fractions, local_step (fraction of the change moved
    toward nominal in the local check), verify_rounds. Fidelities: sampling, refine, verify.
    Linear grids (km/h): margin_nlp_step_kmh (speeds whose modes IPOPT tracks from the start),
    margin_check_step_kmh (numpy check of every margin), hopf_scan_max_kmh (Hopf points are
    reported up to this speed). stability_report: run the folds-of-cycles report at the
    re-verification ("auto": when the dynamics package provides it). nthreads: simulator
    threads (None: SHIMMY_THREADS or all cores).
    """

    amplitude_limit_deg: float = described(
        "Largest amplitude allowed.", unit="deg", example=1, default=1.0
    )
    min_caster_deg: float = described(
        "Smallest caster accepted (binds nothing when the model has no caster_param).",
        unit="deg",
        example=0.75,
        default=0.75,
    )
    margin_required: float = described(
        "Required Hopf margin ε.", unit="1/s", example=0.05, default=0.05
    )
    margin_extend_kmh: float = described(
        "Operating range extension on both sides for the margin.",
        unit="km/h",
        example=5,
        default=5.0,
    )
    priorities: tuple[str, ...] = described(
        "Order of the goals.", example=["shimmy", "margin", "closeness"], default=PRIORITY_NAMES
    )
    weights: dict[str, float] = described(
        "Edge name -> weight of its relative change (dimensionless).",
        example={},
        default_factory=dict,
    )
    n_samples: int = described("Sobol designs sampled (count).", example=32, default=32)
    margin_path: int = described(
        "IPOPT closest designs at intermediate margins (count).", example=3, default=3
    )
    line_endpoints: int = described("Segments of the line search (count).", example=3, default=3)
    line_rounds: int = described("Line-search rounds (count).", example=2, default=2)
    polish_rounds: int = described("Polishing rounds (count).", example=4, default=4)
    polish_fractions: tuple[float, ...] = described(
        "Step fractions of the polishing (dimensionless).",
        example=[1, 0.5],
        default=(1.0, 0.5, 0.25, 0.1),
    )
    local_check: bool = described("The closeness check ran (bool).", example=True, default=True)
    local_step: float = described(
        "Fraction moved toward nominal in the local check.", example=0.1, default=0.1
    )
    verify_rounds: int = described("Re-verification rounds at most (count).", example=3, default=3)
    margin_nlp_step_kmh: float = described(
        "Speed step of the modes IPOPT tracks.", unit="km/h", example=5, default=5.0
    )
    margin_check_step_kmh: float = described(
        "Speed step of the numpy check of every margin.", unit="km/h", example=1, default=1.0
    )
    hopf_scan_max_kmh: float = described(
        "Hopf points reported up to.", unit="km/h", example=200, default=200.0
    )
    stability_report: bool | str = described(
        "Run the stability report: true, false or 'auto'.", example="auto", default="auto"
    )
    sampling: Fidelity = described("Simulation fidelity of the sampling stage.", default=SAMPLING)
    refine: Fidelity = described("Simulation fidelity of the refinement stage.", default=REFINE)
    verify: Fidelity = described(
        "Simulation fidelity of the re-verification (the sweep protocol).", default=VERIFY
    )
    nthreads: int | None = described(
        "Simulator threads (count); null: all cores.", example=None, default=None
    )

    def validate(self) -> RecommendOptions:
        def pos(name: str, strict: bool = True) -> None:
            v = float(getattr(self, name))
            if not math.isfinite(v) or (v <= 0 if strict else v < 0):
                raise OptionError(name, f"must be {'>' if strict else '>='} 0, got {v}")

        pos("amplitude_limit_deg")
        pos("margin_extend_kmh", strict=False)
        pos("margin_nlp_step_kmh")
        pos("margin_check_step_kmh")
        if not math.isfinite(self.margin_required):
            raise OptionError("margin_required", "must be finite")
        pr = tuple(self.priorities)
        if sorted(pr) != sorted(PRIORITY_NAMES):
            raise OptionError(
                "priorities", f"give an order of {', '.join(PRIORITY_NAMES)}, got {', '.join(pr)}"
            )
        self.priorities = pr
        for name in (
            "n_samples",
            "line_endpoints",
            "line_rounds",
            "polish_rounds",
            "verify_rounds",
            "margin_path",
        ):
            v = getattr(self, name)
            if int(v) != v or v < (1 if name in ("n_samples", "verify_rounds") else 0):
                raise OptionError(name, f"must be a non-negative integer, got {v}")
        fr = tuple(float(f) for f in self.polish_fractions)
        if not fr or any(not (0 < f <= 1) for f in fr):
            raise OptionError("polish_fractions", f"fractions in (0, 1], got {fr}")
        self.polish_fractions = tuple(sorted(fr, reverse=True))
        if not (0 < self.local_step < 1):
            raise OptionError("local_step", f"must be in (0, 1), got {self.local_step}")
        return self

    def to_dict(self) -> dict:
        out = asdict(self)
        out["priorities"] = list(self.priorities)
        return out


def make_options(options: RecommendOptions | Mapping | None) -> RecommendOptions:
    """Options from an instance, a mapping of field names (unknown names raise) or None."""
    if options is None:
        return RecommendOptions().validate()
    if isinstance(options, RecommendOptions):
        return options.validate()
    names = {f.name for f in fields(RecommendOptions)}
    kw = {}
    for k, v in dict(options).items():
        if k not in names:
            raise OptionError(k, f"unknown option; known: {', '.join(sorted(names))}")
        if k in ("sampling", "refine", "verify") and isinstance(v, Mapping):
            base = getattr(RecommendOptions, k) if hasattr(RecommendOptions, k) else None
            v = (base or Fidelity(k, 1.0)).with_(**v)
        kw[k] = v
    return RecommendOptions(**kw).validate()
