"""Can the smoothed friction law give the paper's small stable cycles? The linearisation says when.

At θ̇ = 0 the smoothed Stribeck torque M·μf(θ̇) is a viscous damper of M·μs·σr (μf'(0) = μs·σr),
so the friction-included linearisation of straight running is the friction-excluded one with
every kingpin damping c_l raised by M·μs·σr. A Hopf point (and the small cycle born there) exists
iff M·μs·σr < c*(v) for some v, c*(v) the largest damping added to c_l1 and c_l2 that leaves a
shimmy mode unstable (:func:`dynamics.linear.damping.critical_added_damping`). This script

1. checks the equivalence on the Jacobians at x = 0 (max |J_incl − J_excl(c_l + M·μs·σr)|);
2. gives c*_max per adhesion of the paper (μ 0.8, 0.6, 0.5, 0.4) against M·μs·σr of the default
   and of the ``paper_fit`` preset, and checks the prediction with the Hopf search (friction
   included) at σr just below and above the critical σr = c*_max / (M·μs), μ = 0.4;
3. shows the small cycle that appears at μ = 0.4 when σr is below it: the Hopf points, the
   cycle shot from a 2° excitation at the c* peak speed, its amplitude and Floquet
   multipliers, and σr·|θ̇|max on it (< 1: the "dry" friction acts as a weak viscous damper).

Last line: JSON. Run: ``python bench/small_cycle.py [--preset paper_fit]``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from dynamics import KMH, get_model
from dynamics.linear import equilibrium_stability, parameter_vector, rest_jacobian
from dynamics.linear.damping import critical_added_damping
from dynamics.orbits import find_orbit, get_shooter

DAMPERS = ("c_l1", "c_l2")
MUS = (0.8, 0.6, 0.5, 0.4)


def viscous_equivalent(ps) -> float:
    """M·μs·σr (N·m·s/rad): the friction's damping at zero rate."""
    v = ps.values
    return v["M"] * v["mu_s"] * v["sigma_r"]


def with_mu(model, ps, mu: float):
    return ps.copy(**dict.fromkeys(model.adhesion_params, mu))


def equivalence_error(model, ps) -> float:
    """max |J_incl − J_excl(c_l + M·μs·σr)| over a few speeds (1/s²)."""
    cf = viscous_equivalent(ps)
    bumped = ps.copy(**{n: ps.values[n] + cf for n in DAMPERS})
    err = 0.0
    for v in (10.0, 40.0, 90.0):
        a = rest_jacobian(model, parameter_vector(model, ps, v * KMH, "included"))
        b = rest_jacobian(model, parameter_vector(model, bumped, v * KMH, "excluded"))
        err = max(err, float(np.max(np.abs(a - b))))
    return err


def hopf_speeds(model, ps) -> list[float]:
    eq = equilibrium_stability(model, ps, 1.0 * KMH, 120.0 * KMH, n=120)
    return [round(v / KMH, 3) for v, _ in eq.hopf]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper_fit", help="the second parameter set (a preset)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    model = get_model("dual_axle_9dof")
    sets = {"default": model.param_set(), args.preset: model.param_set(preset=args.preset)}
    speeds = np.arange(2.0, 120.5, 1.0) * KMH
    out: dict = {"equivalence_error": {k: equivalence_error(model, p) for k, p in sets.items()}}
    crit = {}
    for mu in MUS:
        cd = critical_added_damping(model, with_mu(model, sets["default"], mu), speeds, DAMPERS)
        crit[mu] = cd
        print(
            f"mu {mu}: c*_max {cd.c_max:.2f} N·m·s/rad at {cd.speed_at_max / KMH:.0f} km/h "
            f"({cd.frequency_hz:.2f} Hz)",
            flush=True,
        )
    out["c_star_max"] = {
        str(mu): {
            "c_max": cd.c_max,
            "speed_kmh": cd.speed_at_max / KMH,
            "frequency_hz": cd.frequency_hz,
        }
        for mu, cd in crit.items()
    }
    out["sets"] = {}
    for name, ps in sets.items():
        cf = viscous_equivalent(ps)
        hopf = {str(mu): hopf_speeds(model, with_mu(model, ps, mu)) for mu in MUS}
        out["sets"][name] = {
            "M": ps.values["M"],
            "mu_s": ps.values["mu_s"],
            "sigma_r": ps.values["sigma_r"],
            "viscous_equivalent": cf,
            "c_l1": ps.values["c_l1"],
            "c_l2": ps.values["c_l2"],
            "hopf_friction_included_kmh": hopf,
        }
        print(f"{name}: M·μs·σr = {cf:.1f} N·m·s/rad; Hopf (friction included) {hopf}", flush=True)
    # the threshold, checked at μ = 0.4 with the second set's M and μs
    base = with_mu(model, sets[args.preset], 0.4)
    # c* depends on c_l: recompute for this set's dampers
    cd = critical_added_damping(model, base, speeds, DAMPERS)
    s_crit = cd.c_max / (base.values["M"] * base.values["mu_s"])
    checks = {}
    for f in (0.95, 1.05):
        checks[str(f)] = hopf_speeds(model, base.copy(sigma_r=f * s_crit))
    out["threshold_mu_0.4"] = {
        "c_max": cd.c_max,
        "speed_kmh": cd.speed_at_max / KMH,
        "sigma_r_critical": s_crit,
        "hopf_kmh_at_factor": checks,
    }
    print(
        f"{args.preset}, mu 0.4: c*_max {cd.c_max:.2f}, critical sigma_r {s_crit:.3f} s/rad; "
        f"Hopf at 0.95x {checks['0.95']}, at 1.05x {checks['1.05']}",
        flush=True,
    )
    cycles = []
    for f in (0.5, 0.8):
        ps = base.copy(sigma_r=f * s_crit)
        v = cd.speed_at_max
        orb = find_orbit(model, ps, v, excitation_rad=math.radians(2.0), t_settle=60.0)
        row = {"sigma_r": f * s_crit, "speed_kmh": v / KMH, "converged": orb.converged}
        if orb.converged:
            sh = get_shooter(model)
            _, X, _ = sh.trajectory(orb.x0, orb.period_s, model.pvec(ps, v), orb.n_steps // sh.K)
            rates = [model.state_index(f"{w}_dot") for w in model.wheels]
            rate = float(np.max(np.abs(X[:, rates])))
            mult = sorted(orb.multipliers, key=abs, reverse=True)[:4]
            row.update(
                amplitude_deg=[math.degrees(a) for a in orb.amplitude[:4]],
                period_s=orb.period_s,
                stable=bool(orb.stable),
                floquet_max_abs=orb.floquet_max_abs,
                leading_multipliers=[[float(m.real), float(m.imag)] for m in mult],
                max_rate_rad_s=rate,
                sigma_r_times_rate=f * s_crit * rate,
                hopf_kmh=hopf_speeds(model, ps),
            )
            print(
                f"sigma_r {f * s_crit:.3f}: small cycle at {v / KMH:.0f} km/h, amplitude "
                f"{', '.join(f'{a:.3f}' for a in row['amplitude_deg'])}°, stable {orb.stable}, "
                f"|multiplier|max {orb.floquet_max_abs:.4f}, "
                f"σr·|θ̇|max {row['sigma_r_times_rate']:.3f}",
                flush=True,
            )
        cycles.append(row)
    out["small_cycles_mu_0.4"] = cycles
    out["wall_seconds"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
