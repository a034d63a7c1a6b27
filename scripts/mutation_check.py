#!/usr/bin/env python3
"""Mutation spot check: break one thing at a time and show which test notices.

Each mutant replaces one exact piece of source text (found exactly once) in a throw-away copy
of the repository's tracked files, then runs the tests named for it there (``pytest -x``, the
copy first on PYTHONPATH, a private kernel cache). A mutant is *killed* when a test fails; it
*survives* when they all pass; *error* means pytest could not run (collection or usage error).
First the same tests run on the unchanged copy and must pass, else the check is void.

Usage: .venv/bin/python scripts/mutation_check.py [--only ID ...] [--list] [--keep]
Prints a Markdown table mutant → test that caught it; exits 1 if a mutant survived or errored.
Not part of ./scripts/test (about 5-10 minutes on 2 cores); run it after changing a detector,
a law or a metric, and add a mutant when you add one.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Mutant", "MUTANTS", "main"]

REPO = Path(__file__).resolve().parents[1]
DET = "tests/dynamics/test_detectors.py::"
DUAL = "tests/dynamics/test_dual_axle.py::"
WV = "tests/dynamics/test_whole_vehicle.py::"
SWEEP = "tests/dynamics/test_sweep.py::"


@dataclass(frozen=True)
class Mutant:
    """One change: in ``path`` replace ``old`` (must occur exactly once) by ``new``."""

    id: str
    what: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]


MUTANTS: tuple[Mutant, ...] = (
    Mutant(
        "friction-stribeck",
        "Stribeck peak μs/μk inverted (μk/μs)",
        "dynamics/laws.py",
        "(mu_s / mu_k - 1.0)",
        "(mu_k / mu_s - 1.0)",
        (
            DUAL + "test_equations_are_the_spec_equations",
            DUAL + "test_free_mechanism_energy_decays",
        ),
    ),
    Mutant(
        "tyre-adhesion-C",
        "adhesion shape factor C* = (5 − μ)/5 C instead of /4",
        "dynamics/laws.py",
        "cs = (5.0 - mu) / 4.0 * c_shape",
        "cs = (5.0 - mu) / 5.0 * c_shape",
        (WV + "test_magic_formula_adhesion", DUAL + "test_equations_are_the_spec_equations"),
    ),
    Mutant(
        "tyre-inner-B",
        "plain B in the inner atan (spec decision 7 says B*)",
        "dynamics/laws.py",
        "e * ca.atan(bs * x)",
        "e * ca.atan(b * x)",
        (WV + "test_magic_formula_adhesion", DUAL + "test_equations_are_the_spec_equations"),
    ),
    Mutant(
        "dual-roll-stiffness",
        "roll stiffness 2ρRh² (the paper's Q3/Q6 typo, spec decision 4)",
        "dynamics/models/dual_axle_9dof.py",
        '2.0 * p["rho"] * h**2',
        '2.0 * p["rho"] * p["R"] * h**2',
        (
            DUAL + "test_equations_are_the_spec_equations",
            DUAL + "test_jacobian_of_the_spec_equations_by_finite_differences",
        ),
    ),
    Mutant(
        "wv-gyro-camber",
        "7-DOF gyroscopic term without the camber factor η",
        "dynamics/models/whole_vehicle_7dof.py",
        'gyro = p["eta"] * H',
        "gyro = H",
        (WV + "test_jacobian_of_the_spec_equations_by_finite_differences",),
    ),
    Mutant(
        "pd-test-function",
        "PD test function reads the positive real multipliers",
        "dynamics/continuation/events.py",
        "(mult.real < 0)]",
        "(mult.real > 0)]",
        (DET + "test_period_doubling_detected_at_its_analytic_location",),
    ),
    Mutant(
        "ns-test-function",
        "NS test function: modulus − 1.001 (the torus detected late)",
        "dynamics/continuation/events.py",
        "return float(np.max(np.abs(cplx))) - 1.0 if cplx.size else -1.0",
        "return float(np.max(np.abs(cplx))) - 1.001 if cplx.size else -1.0",
        (DET + "test_neimark_sacker_detected_at_its_analytic_location",),
    ),
    Mutant(
        "crossing-refinement-off",
        "PD/NS points not refined (chord interpolation only)",
        "dynamics/continuation/events.py",
        "r = _refine_crossing(cyc, a, b, phi, omega, kind, s) if refine else None",
        "r = None",
        (DET + "test_period_doubling_detected_at_its_analytic_location",),
    ),
    Mutant(
        "threshold-one-unstable",
        "trigger threshold keeps cycles with any number of unstable multipliers",
        "dynamics/continuation/report.py",
        "keep = p is not None and (p.n_unstable == 1 or",
        "keep = p is not None and (p.n_unstable >= 1 or",
        (DET + "test_trigger_threshold_keeps_cycles_with_exactly_one_unstable_multiplier",),
    ),
    Mutant(
        "sim-default-atol",
        "simulator's default absolute convergence tolerance 2e-3° instead of 1e-3°",
        "dynamics/simulate.py",
        "atol: float = math.radians(1e-3),",
        "atol: float = math.radians(2e-3),",
        (DET + "test_default_convergence_tolerance_fires_when_the_readme_says",),
    ),
    Mutant(
        "sim-default-rtol",
        "simulator's default relative convergence tolerance 1e-3 instead of 5e-4",
        "dynamics/simulate.py",
        "rtol: float = 5e-4,",
        "rtol: float = 1e-3,",
        (DET + "test_default_convergence_tolerance_fires_when_the_readme_says",),
    ),
    Mutant(
        "protocol-relative-threshold",
        "protocol coexistence needs a 10 % difference instead of 5 %",
        "dynamics/metrics.py",
        "COEX_REL = 0.05",
        "COEX_REL = 0.1",
        (SWEEP + "test_protocol_coexistence_threshold_rule",),
    ),
    Mutant(
        "protocol-failed-cases",
        "a failed case may take part in a coexistence claim",
        "dynamics/metrics.py",
        "both = valid[:, a] & valid[:, b]",
        "both = valid[:, a] | valid[:, b]",
        (SWEEP + "test_protocol_coexistence_threshold_rule",),
    ),
    Mutant(
        "protocol-interval-end",
        "a coexistence interval ends one grid point late",
        "dynamics/metrics.py",
        "end = i if m else i - 1",
        "end = i",
        (SWEEP + "test_intervals_and_ranges",),
    ),
)


def _copy_repo(dest: Path) -> None:
    """The tracked files of the work tree (as they are now) into dest."""
    out = subprocess.run(
        ["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True
    ).stdout.decode()
    for rel in filter(None, out.split("\0")):
        src = REPO / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def _pytest(copy: Path, cache: Path, tests: tuple[str, ...]) -> tuple[int, str, float]:
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "SHIMMY_STRICT_SKIPS")}
    env |= {
        "PYTHONPATH": str(copy),
        "SHIMMY_CACHE_DIR": str(cache),
        "MPLBACKEND": "Agg",
        "PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1",  # these tests need no third-party plugin
    }
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-rf", "-p", "no:cacheprovider", *tests]
    t0 = time.monotonic()
    r = subprocess.run(cmd, cwd=copy, env=env, capture_output=True, text=True, timeout=1800)
    return r.returncode, r.stdout + r.stderr, time.monotonic() - t0


def _first_failure(output: str) -> str:
    m = re.search(r"^FAILED (\S+)", output, re.M)
    return m.group(1) if m else "?"


def _mutate(copy: Path, mut: Mutant) -> None:
    p = copy / mut.path
    text = p.read_text(encoding="utf-8")
    n = text.count(mut.old)
    if n != 1:
        raise SystemExit(f"{mut.id}: {mut.old!r} occurs {n} times in {mut.path} (need 1)")
    p.write_text(text.replace(mut.old, mut.new), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=None, help="mutant ids to run")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--keep", action="store_true", help="keep the temporary copies")
    args = ap.parse_args(argv)
    muts = [m for m in MUTANTS if args.only is None or m.id in args.only]
    if args.list:
        for m in muts:
            print(f"{m.id}: {m.what} ({m.path})")
        return 0
    root = Path(tempfile.mkdtemp(prefix="shimmy-mutants-"))
    cache = root / "kernel-cache"
    rows, bad = [], 0
    try:
        base = root / "original"
        _copy_repo(base)
        tests = tuple(dict.fromkeys(t for m in muts for t in m.tests))
        rc, out, secs = _pytest(base, cache, tests)
        if rc != 0:
            print(out[-4000:])
            print(f"the unmutated tests do not pass (pytest exit {rc}): check void")
            return 2
        print(f"unmutated: {len(tests)} tests pass ({secs:.0f} s)", flush=True)
        for m in muts:
            copy = root / m.id
            shutil.copytree(base, copy)
            _mutate(copy, m)
            rc, out, secs = _pytest(copy, cache, m.tests)
            if rc == 1:
                verdict, by = "killed", _first_failure(out)
            elif rc == 0:
                verdict, by, bad = "SURVIVED", "-", bad + 1
            else:
                verdict, by, bad = (
                    f"error (pytest exit {rc})",
                    out.strip().splitlines()[-1],
                    bad + 1,
                )
            rows.append((m, verdict, by, secs))
            print(f"{m.id}: {verdict} by {by} ({secs:.0f} s)", flush=True)
            if not args.keep:
                shutil.rmtree(copy, ignore_errors=True)
    finally:
        if not args.keep:
            shutil.rmtree(root, ignore_errors=True)
    print()
    print("| mutant | change | file | verdict | caught by |")
    print("| --- | --- | --- | --- | --- |")
    for m, verdict, by, _ in rows:
        print(f"| {m.id} | {m.what} | {m.path} | {verdict} | `{by}` |")
    print(f"\n{len(rows) - bad} of {len(rows)} mutants killed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
