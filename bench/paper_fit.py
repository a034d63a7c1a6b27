"""The paper fit: calibrate the dual-axle model to the paper's published tables.

Data: ``examples/calibration/paper_tables.csv`` (the project's copy, source in its header).
Method: the two-stage fit of :mod:`optimizer.calibration.staged`. Stage 1 fits the rows that
have a smooth equivalent by least squares with exact derivatives (the outer edges of each
condition's multiple-limit-cycle region as the lowest / highest fold of cycles, the max swings
as the peak of the stable branch); stage 2 evaluates every row by the sweep protocol itself on
the paper's grid (``--speed-step`` 0.5 km/h, ``--caster-step`` 0.02°) at the spec default and
at the fit. Bounds (edge units): M 10–200 N·m, σr 10–200 s/rad, κ 0.5–20 s/rad, μs 0.3–1.0,
μk 0.1–0.6, c_l1 / c_l2 10–500 N·m·s/rad (``--fit`` picks a subset; M·μk and M·μs are what the
law sees, so M, μs and μk together have one flat direction: fit at most two of them).

Prints the side-by-side table (paper, default, fitted, unit, within the paper's resolution);
``--plot FILE.png`` draws the figure (:func:`draw`). Last line: JSON.
Run: ``python bench/paper_fit.py [--fit M] [--polish 12] [--plot docs/paper_fit.png]``
(the defaults are the run behind the ``paper_fit`` preset).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from dynamics import get_model
from optimizer.calibration import CalibrationSettings, calibrate, parse_csv

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "examples/calibration/paper_tables.csv"

#: Physically sensible bounds of the fitted parameters (edge units), as the note states.
BOUNDS = {
    "M": (10.0, 200.0),
    "sigma_r": (10.0, 200.0),
    "kappa": (0.5, 20.0),
    "mu_s": (0.3, 1.0),
    "mu_k": (0.1, 0.6),
    "c_l1": (10.0, 500.0),
    "c_l2": (10.0, 500.0),
}
#: The paper's resolution of a row: its speed grid, its caster grid, 0.05° for swings (it
#: gives three decimals, but a swing read off a 0.5 km/h grid moves by that much).
RESOLUTION = {
    "protocol_edge_kmh": 0.5,
    "fold_kmh": 0.5,
    "caster_edge_deg": 0.02,
    "max_swing_deg": 0.05,
    "no_coexistence": 0.0,
}


def within(quantity: str, model: float | None, value: float) -> bool:
    """The model value is within the paper's resolution of the paper's value."""
    return model is not None and abs(model - value) <= RESOLUTION[quantity] + 1e-9


def side_by_side(residuals: list[dict]) -> list[dict]:
    """Per data row: where (μ per wheel, axle, edge), paper, default, fitted, unit, and whether
    each model is within the paper's resolution."""
    out = []
    for r in residuals:
        out.append(
            {
                "row": r["row"],
                "quantity": r["quantity"],
                "mu": r["mu"],
                "axle": r.get("axle"),
                "edge": r.get("edge"),
                "speed_kmh": r.get("speed_kmh"),
                "unit": r["unit"],
                "paper": r["value"],
                "default": r.get("model_start"),
                "fitted": r["model"],
                "default_within": within(r["quantity"], r.get("model_start"), r["value"]),
                "fitted_within": within(r["quantity"], r["model"], r["value"]),
                "reason": r["reason"],
            }
        )
    return out


def _f(x: float | None) -> str:
    """A table cell: 4 significant digits, 0 below 0.001 (a decayed swing)."""
    return "—" if x is None else "0" if abs(x) < 1e-3 else f"{x:.4g}"


def markdown(table: list[dict]) -> str:
    """The side-by-side table as Markdown (the README's)."""
    lines = [
        "| row | quantity | μ (wheels 1–4) | axle | edge | paper | default | fitted | unit | "
        "within resolution: default / fitted |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t in table:
        mu = "/".join(f"{x:g}" for x in t["mu"]) if t["mu"] else ""
        lines.append(
            f"| {t['row']} | {t['quantity']} | {mu} | {t['axle'] or ''} | {t['edge'] or ''} | "
            f"{_f(t['paper'])} | {_f(t['default'])} | {_f(t['fitted'])} | {t['unit']} | "
            f"{'yes' if t['default_within'] else 'no'} / {'yes' if t['fitted_within'] else 'no'} |"
        )
    return "\n".join(lines)


def _paper_intervals(table: list[dict], quantity: str) -> dict[tuple, list[list[float]]]:
    """{μ tuple: [[lo, hi], ...]} of the paper from consecutive lo / hi rows (axle 1 or both)."""
    out: dict[tuple, list[list[float]]] = {}
    for t in table:
        if t["quantity"] != quantity or t["axle"] not in ("both", "axle1", "1", None):
            continue
        ivs = out.setdefault(tuple(t["mu"]), [])
        if t["edge"] == "lo":
            ivs.append([t["paper"], t["paper"]])
        elif ivs:
            ivs[-1][1] = t["paper"]
    return out


def draw(table: list[dict], protocol: dict, path: str, title: str) -> None:
    """Three panels: speed intervals with multiple limit cycles per adhesion case (paper,
    default, fitted), max swing per axle and case, caster intervals at 40 km/h."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def model_ivs(which: str, kind: str) -> dict[tuple, list]:
        return {
            tuple(s["mu"]): s["intervals"].get("axle1", [])
            for s in protocol.get(which, [])
            if s["kind"] == kind
        }

    colours = {"paper": "black", "default": "tab:blue", "fitted": "tab:red"}
    fig, axes = plt.subplots(1, 3, figsize=(16, 6.5), gridspec_kw={"width_ratios": [2.2, 1.6, 1.0]})
    # 1: speed intervals
    ax = axes[0]
    paper = _paper_intervals(table, "protocol_edge_kmh")
    cases = []
    for t in table:
        key = tuple(t["mu"])
        if t["quantity"] in ("protocol_edge_kmh", "no_coexistence") and key not in cases:
            cases.append(key)
    mods = {w: model_ivs(w, "speed") for w in ("start", "fitted")}
    for i, key in enumerate(cases):
        y = len(cases) - 1 - i
        for j, (who, ivs) in enumerate(
            (
                ("paper", paper.get(key, [])),
                ("default", mods["start"].get(key, [])),
                ("fitted", mods["fitted"].get(key, [])),
            )
        ):
            yy = y + 0.25 - 0.25 * j
            for lo, hi in ivs:
                ax.plot(
                    [lo, hi],
                    [yy, yy],
                    color=colours[who],
                    lw=5,
                    solid_capstyle="butt",
                    label=who if (i, lo) == (0, ivs[0][0]) else None,
                )
            if not ivs:
                ax.plot([5], [yy], marker="x", color=colours[who])
    ax.set_yticks(range(len(cases)))
    ax.set_yticklabels(["μ " + "/".join(f"{x:g}" for x in k) for k in reversed(cases)])
    ax.set_xlabel("speed (km/h)")
    ax.set_xlim(0, 100)
    ax.set_title("speeds where 2° and 10° excitations settle apart\n(× = none)")
    ax.grid(axis="x", alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys(), loc="lower right")
    # 2: max swings
    ax = axes[1]
    sw = [t for t in table if t["quantity"] == "max_swing_deg"]
    labels = []
    for n, t in enumerate(sw):
        for j, who in enumerate(("paper", "default", "fitted")):
            v = t[who]
            if v is not None:
                ax.barh(len(sw) - 1 - n + 0.27 * (1 - j), v, height=0.26, color=colours[who])
        labels.append("μ " + "/".join(f"{x:g}" for x in t["mu"]) + f" axle {t['axle'][-1]}")
    ax.set_yticks(range(len(sw)))
    ax.set_yticklabels(list(reversed(labels)), fontsize=8)
    ax.set_xlabel("max swing (deg)")
    ax.set_title("maximum swing angle per axle")
    ax.grid(axis="x", alpha=0.3)
    # 3: caster intervals
    ax = axes[2]
    cpaper = _paper_intervals(table, "caster_edge_deg")
    cm = {w: model_ivs(w, "caster") for w in ("start", "fitted")}
    ckeys = list(cpaper)
    for i, key in enumerate(ckeys):
        y = len(ckeys) - 1 - i
        for j, (who, ivs) in enumerate(
            (
                ("paper", cpaper[key]),
                ("default", cm["start"].get(key, [])),
                ("fitted", cm["fitted"].get(key, [])),
            )
        ):
            yy = y + 0.25 - 0.25 * j
            for lo, hi in ivs:
                ax.plot([lo, hi], [yy, yy], color=colours[who], lw=5, solid_capstyle="butt")
            if not ivs:
                ax.plot([0.5], [yy], marker="x", color=colours[who])
    ax.set_yticks(range(len(ckeys)))
    ax.set_yticklabels(["μ " + f"{k[0]:g}" for k in reversed(ckeys)])
    ax.set_xlabel("caster (deg) at 40 km/h")
    ax.set_title("caster intervals, axle 1")
    ax.grid(axis="x", alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fit", default="M", help="parameters to fit (comma-separated)")
    ap.add_argument("--starts", type=int, default=3)
    ap.add_argument("--speed-step", type=float, default=0.5, help="stage-2 speed grid, km/h")
    ap.add_argument("--caster-step", type=float, default=0.02, help="stage-2 caster grid, deg")
    ap.add_argument("--no-profiles", action="store_true")
    ap.add_argument(
        "--polish",
        type=int,
        default=12,
        help="protocol evaluations of the full chi2 along M's stage-1 profile (0: none)",
    )
    ap.add_argument("--polish-scan", type=int, default=6, help="of which spread over M's box")
    ap.add_argument("--plot", help="write the figure to FILE.png")
    ap.add_argument("--markdown", help="write the side-by-side table to FILE.md")
    args = ap.parse_args()
    fit = [f.strip() for f in args.fit.split(",") if f.strip()]
    model = get_model("dual_axle_9dof")
    data = parse_csv(DATA.read_text(), model, source=str(DATA.relative_to(ROOT)))
    t0 = time.perf_counter()
    s = CalibrationSettings(
        n_starts=args.starts,
        profiles=not args.no_profiles,
        protocol_method="two_stage",
        protocol_speed_step_kmh=args.speed_step,
        protocol_caster_step_deg=args.caster_step,
        polish_evaluations=args.polish,
        polish_parameter="M",
        polish_scan=args.polish_scan,
    )
    res = calibrate(
        model, model.param_set(), data, fit, {k: BOUNDS[k] for k in fit}, settings=s
    ).to_dict()
    wall = time.perf_counter() - t0
    st = res["stages"]
    for name, p in res["parameters"].items():
        print(
            f"{name} = {p['value']:.5g} {p['unit']} (start {p['start']:g}); Wald 95% {p['ci95']}; "
            f"profile 95% {p['ci95_profile']}; identifiable {p['identifiable']}"
            + (" at bound" if p["at_bound"] else ""),
            flush=True,
        )
    s1 = st["stage1"]
    print(
        f"stage 1: {len(s1['rows'])} rows, chi2 {s1['chi2']:.4g} (dof {s1['dof']}), "
        f"{s1['evaluations']} evaluations, {s1['seconds']:.0f} s; stage 2: "
        f"{st['stage2']['seconds']:.0f} s; start evaluated in {st.get('start_seconds', 0):.0f} s",
        flush=True,
    )
    pol = st.get("polish")
    if pol:
        print(
            f"polish ({pol['message']}): full chi2 {pol['chi2_before']:.5g} -> "
            f"{pol['chi2_after']:.5g}; {st['stage2'].get('polish_seconds', 0):.0f} s",
            flush=True,
        )
        for pt in pol["path"]:
            print(
                f"  {pol['parameter']} {pt['value']:.4g}: full chi2 {pt['chi2']:.5g}, "
                f"stage-1 chi2 {pt['chi2_stage1']:.5g}",
                flush=True,
            )
    table = side_by_side(res["residuals"])
    print(markdown(table), flush=True)
    if args.markdown:
        Path(args.markdown).write_text(markdown(table) + "\n")
    if args.plot:
        fitted = ", ".join(f"{k} {v['value']:.4g}" for k, v in res["parameters"].items())
        draw(table, st["protocol"], args.plot, f"paper vs spec default vs fitted ({fitted})")
    out = {
        "fit": fit,
        "parameters": res["parameters"],
        "correlation": res["correlation"],
        "chi2": res["chi2"],
        "dof": res["dof"],
        "p_value": res["p_value"],
        "stage1": {k: s1[k] for k in ("chi2", "dof", "p_value", "evaluations", "seconds")},
        "stage2_seconds": st["stage2"]["seconds"],
        "polish": st.get("polish"),
        "start_seconds": st.get("start_seconds"),
        "wall_seconds": round(wall, 1),
        "goal_seconds": 1800,
        "rows_within_resolution": {
            "fitted": sum(t["fitted_within"] for t in table),
            "default": sum(t["default_within"] for t in table),
            "of": len(table),
        },
        "parameters_used": res["parameters_used"],
        "protocol": st["protocol"],
        "table": table,
    }
    print(json.dumps(out, default=str))


if __name__ == "__main__":
    main()
