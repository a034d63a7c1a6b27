"""The .tir reduction against the spec's Table 1 tyre, an independent MF 6.1 evaluation, the
file's units, both models and the public example files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from dynamics import DEG, KMH, get_model
from dynamics.laws import magic_formula
from dynamics.linear import find_hopf_points
from dynamics.sweep import run_sweep
from dynamics.tyres import apply_tyre, mf_lateral_force, parse_tir, read_tir, reduce_tyre

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "tyres"

#: The dual-axle spec's Table 1 (Pacejka-89, Fz kN, alpha deg), its load, sigma and trail.
TABLE1 = (-22.1, 1011.0, 1078.0, 1.82, 0.208, 0.0, -0.354, 0.707)
TABLE1_C, FZ, SIGMA, TRAIL = 1.3, 4214.0, 1.216, 0.05
#: Scaling factors of the written file (none is 1, so each must be applied).
SCALES = {"LFZO": 1.1, "LCY": 1.04, "LMUY": 0.95, "LEY": 1.1, "LKY": 0.9, "LTR": 1.2}


def table1_at(fz: float) -> dict[str, float]:
    """Table 1's D (N), cornering stiffness (N/rad) and E at load fz (N), from the spec."""
    a1, a2, a3, a4, a5, a6, a7, a8 = TABLE1
    f = fz / 1000.0
    return {
        "D": a1 * f**2 + a2 * f,
        "K": a3 * math.sin(a4 * math.atan(a5 * f)) / DEG,
        "E": a6 * f**2 + a7 * f + a8,
    }


def table1_coefficients(fnomin: float = 3000.0) -> dict[str, float]:
    """MF 6.1 coefficients with FNOMIN != Fz and non-zero PDY2, PEY2, PKY2 whose reduction at
    FZ is Table 1's tyre (D, Kyα, E, C) with the spec's sigma and trail."""
    s = SCALES
    fz0 = fnomin * s["LFZO"]
    dfz = (FZ - fz0) / fz0
    t = table1_at(FZ)
    p = {"FNOMIN": fnomin, "UNLOADED_RADIUS": 0.52, **s}
    p["PCY1"] = TABLE1_C / s["LCY"]
    p["PDY2"] = -0.12
    p["PDY1"] = t["D"] / FZ / s["LMUY"] - p["PDY2"] * dfz
    p["PEY2"] = 0.25
    p["PEY1"] = t["E"] / s["LEY"] - p["PEY2"] * dfz
    p["PKY2"], p["PKY4"] = 1.7, 1.9
    p["PKY1"] = -t["K"] / (fz0 * math.sin(p["PKY4"] * math.atan(FZ / (p["PKY2"] * fz0))) * s["LKY"])
    p["PCFY1"], p["PCFY2"] = 0.3, 0.05
    p["LATERAL_STIFFNESS"] = t["K"] / SIGMA / (1.0 + p["PCFY1"] * dfz + p["PCFY2"] * dfz**2)
    p["QDZ2"] = 0.02
    p["QDZ1"] = TRAIL * fz0 / (FZ * p["UNLOADED_RADIUS"] * s["LTR"]) - p["QDZ2"] * dfz
    return p


def write_tir(p: dict[str, float], units: str = "si") -> str:
    """A .tir text of MF 6.1 coefficients ``p`` (SI); units "mm" writes lengths in mm, forces
    in kN and angles in degrees, converting the values that carry them."""
    length, force, angle = (1e-3, 1e3, DEG) if units == "mm" else (1.0, 1.0, 1.0)
    conv = {
        "UNLOADED_RADIUS": 1 / length,
        "FNOMIN": 1 / force,
        "FZMIN": 1 / force,
        "FZMAX": 1 / force,
        "LATERAL_STIFFNESS": length / force,
        "PKY1": angle,
    }
    sections = {
        "DIMENSION": ("UNLOADED_RADIUS",),
        "VERTICAL": ("FNOMIN",),
        "VERTICAL_FORCE_RANGE": ("FZMIN", "FZMAX"),
        "STRUCTURAL": ("LATERAL_STIFFNESS", "PCFY1", "PCFY2"),
        "SCALING_COEFFICIENTS": tuple(SCALES),
        "LATERAL_COEFFICIENTS": ("PCY1", "PDY1", "PDY2", "PEY1", "PEY2", "PKY1", "PKY2", "PKY4"),
        "ALIGNING_COEFFICIENTS": ("QDZ1", "QDZ2"),
    }
    names = {"si": ("meter", "newton", "radians"), "mm": ("mm", "kN", "degrees")}[units]
    lines = [
        "[MDI_HEADER]",
        "FILE_TYPE = 'tir'  $ written by the test",
        "[UNITS]",
        f"LENGTH = '{names[0]}'",
        f"FORCE = '{names[1]}'",
        f"ANGLE = '{names[2]}'",
        "[MODEL]",
        "FITTYP = 61",
    ]
    for sec, keys in sections.items():
        rows = [f"{k:<20} = {p[k] * conv.get(k, 1.0)!r}" for k in keys if k in p]
        lines += [f"[{sec}]", *rows] if rows else []
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def table1_tir():
    return parse_tir(write_tir({**table1_coefficients(), "FZMIN": 1000.0, "FZMAX": 8000.0}))


def test_reduction_at_fz_is_table1(table1_tir):
    red = reduce_tyre(table1_tir, FZ)
    t = table1_at(FZ)
    assert red.fz == FZ and red.fnomin == 3000.0
    assert red.C == pytest.approx(TABLE1_C, rel=1e-12)
    assert red.D == pytest.approx(t["D"], rel=1e-12)
    assert red.E == pytest.approx(t["E"], rel=1e-12)
    assert red.K_alpha == pytest.approx(t["K"], rel=1e-12)
    assert red.B == pytest.approx(t["K"] / (TABLE1_C * t["D"]), rel=1e-12)
    assert red.sigma == pytest.approx(SIGMA, rel=1e-12)
    assert red.trail == pytest.approx(TRAIL, rel=1e-12)
    # the spec's rounded figures of Table 1 at 4.214 kN
    assert red.D == pytest.approx(3868, abs=1) and red.B_per_deg == pytest.approx(0.2071, abs=1e-4)
    assert red.warnings == [] and red.unrepresented == []


def _fixed_load(red, fz: float) -> dict[str, float]:
    """A reduction's values as a load-independent Pacejka-89 tyre at load fz: D = a2·f,
    BCD = a3·sin(2·atan(f/f)) = a3, E = a8 (what a reader that ignores the load would set)."""
    f = fz / 1000.0
    return {
        "mf_a1": 0.0,
        "mf_a2": red.D / f,
        "mf_a3": red.K_alpha * DEG,
        "mf_a4": 2.0,
        "mf_a5": 1.0 / f,
        "mf_a6": 0.0,
        "mf_a7": 0.0,
        "mf_a8": red.E,
        "mf_C": red.C,
        "sigma": red.sigma,
        "e": red.trail,
    }


def _hopf_kmh(model, ps) -> list[float]:
    pts = find_hopf_points(model, ps, 1.0 * KMH, 150.0 * KMH, n_grid=150)
    return [h.speed_kmh for h in pts if h.other_unstable == 0]


def test_equivalence_hopf_speeds_and_fnomin_reduction_fails(dual, table1_tir):
    base = dual.param_set()
    ps, red = apply_tyre(dual.name, base, table1_tir)
    assert red.fz == base["Fz"]
    ref = _hopf_kmh(dual, base)
    assert ref == pytest.approx([7.47, 118.55], abs=0.01)  # the spec's friction-excluded speeds
    assert _hopf_kmh(dual, ps) == pytest.approx(ref, abs=0.01)
    # the same construction from the reduction at Fz agrees: the test's fixed-load form is sound
    at_fz = base.copy(**_fixed_load(reduce_tyre(table1_tir, FZ), FZ))
    assert _hopf_kmh(dual, at_fz) == pytest.approx(ref, abs=0.01)
    # ... and a reduction at FNOMIN instead of the model's Fz misses them
    at_fnomin = base.copy(**_fixed_load(reduce_tyre(table1_tir, 3000.0), FZ))
    wrong = _hopf_kmh(dual, at_fnomin)
    assert len(wrong) != len(ref) or max(abs(a - b) for a, b in zip(wrong, ref)) > 0.01


def test_equivalence_sweep_amplitudes(dual, table1_tir):
    ps, _ = apply_tyre(dual.name, dual.param_set(), table1_tir)
    speeds, excs = [65.0], (2.0, 10.0)
    ref = run_sweep(dual, dual.param_set(), speeds, excs, mu=0.8)
    got = run_sweep(dual, ps, speeds, excs, mu=0.8)
    assert max(ref.amplitude_deg["theta3"][0]) > 1.0  # the 10° run reaches the large cycle
    for w, rows in ref.amplitude_deg.items():
        np.testing.assert_allclose(got.amplitude_deg[w], rows, rtol=0, atol=1e-6)


def mf61_fy_iso(p: dict[str, float], alpha: float, fz: float) -> float:
    """This test's own MF 6.1 pure lateral force (Pacejka 2012, 4.E19-4.E26) at zero camber,
    nominal pressure, shifts zero; ISO-W sign (positive slip, negative force for PKY1 < 0)."""
    fz0 = p["FNOMIN"] * p["LFZO"]
    dfz = (fz - fz0) / fz0
    c = p["PCY1"] * p["LCY"]
    d = (p["PDY1"] + p["PDY2"] * dfz) * p["LMUY"] * fz
    e = (p["PEY1"] + p["PEY2"] * dfz) * p["LEY"]
    k = p["PKY1"] * fz0 * math.sin(p["PKY4"] * math.atan(fz / (p["PKY2"] * fz0))) * p["LKY"]
    b = k / (c * d)
    return d * math.sin(c * math.atan(b * alpha - e * (b * alpha - math.atan(b * alpha))))


def test_independent_mf61_evaluation_three_loads_ten_slips(dual, table1_tir):
    p = table1_coefficients()
    ps, _ = apply_tyre(dual.name, dual.param_set(), table1_tir)
    coeffs = [ps[f"mf_a{i}"] for i in range(1, 9)]
    slips = np.array([-12.0, -7.5, -4.0, -1.5, -0.3, 0.2, 1.0, 3.0, 6.0, 10.0]) * DEG
    for fz in (2500.0, FZ, 6500.0):
        want = np.array([-mf61_fy_iso(p, a, fz) for a in slips])
        red = reduce_tyre(table1_tir, fz)
        np.testing.assert_allclose(red.force(slips), want, rtol=1e-9)
        # the model's own law with the coefficients set once (at the model's Fz)
        model = [float(magic_formula(a, fz, coeffs, ps["mf_C"], 1.0)) for a in slips]
        np.testing.assert_allclose(model, want, rtol=1e-9)
        np.testing.assert_allclose(mf_lateral_force(table1_tir, slips, fz), want, rtol=1e-9)


def test_units_of_the_file_are_honoured(table1_tir):
    mm = parse_tir(write_tir(table1_coefficients(), units="mm"))
    assert mm.number("UNLOADED_RADIUS") == pytest.approx(0.52, rel=1e-15)
    a, b = reduce_tyre(table1_tir, FZ), reduce_tyre(mm, FZ)
    for k in ("C", "D", "E", "B", "K_alpha", "sigma", "trail"):
        assert getattr(b, k) == pytest.approx(getattr(a, k), rel=1e-12), k


def test_load_outside_fz_range_warns(table1_tir):
    assert reduce_tyre(table1_tir, FZ).warnings == []
    (w,) = reduce_tyre(table1_tir, 9000.0).warnings
    assert "9000 N" in w and "1000..8000 N" in w


def test_whole_vehicle_takes_the_tyre_at_its_front_load(table1_tir):
    wv = get_model("whole_vehicle_7dof")
    base = wv.param_set()
    p = base.values
    fz0 = p["m"] * p["g"] * p["b"] / (2.0 * (p["a"] + p["b"]))  # spec 7.3
    assert fz0 == pytest.approx(5436, abs=1)
    ps, red = apply_tyre(wv.name, base, table1_tir)
    assert red.fz == pytest.approx(fz0, rel=1e-12)
    assert ps["sigma"] == red.sigma and ps["t_p"] == red.trail
    assert ps["mf_a3_rear"] / ps["mf_a3"] == pytest.approx(1186.0 / 1078.0, rel=1e-12)
    coeffs = [ps[f"mf_a{i}"] for i in range(1, 9)]
    slips = np.array([-5.0, 0.5, 3.0]) * DEG
    model = [float(magic_formula(a, fz0, coeffs, ps["mf_C"], 1.0)) for a in slips]
    np.testing.assert_allclose(model, red.force(slips), rtol=1e-12)
    tyre = {*red.coefficients, "sigma", "t_p", "mf_a3_rear"}
    assert {k: v for k, v in ps.values.items() if k not in tyre} == {
        k: v for k, v in base.values.items() if k not in tyre
    }


def test_keep_leaves_named_parameters(dual, table1_tir):
    base = dual.param_set({"sigma": 0.9})
    ps, red = apply_tyre(dual.name, base, table1_tir, keep=["sigma"])
    assert ps["sigma"] == 0.9 and red.sigma == pytest.approx(SIGMA)
    assert ps["e"] == pytest.approx(TRAIL)


def test_mf52_relaxation_and_trail(dual):
    """PAC2002: sigma from PTY1, PTY2 and the trail with R0/FNOMIN, evaluated here by hand."""
    text = write_tir(table1_coefficients()).replace("FITTYP = 61", "FITTYP = 52")
    text = text.replace("[STRUCTURAL]", "[STRUCTURAL]\nPTY1 = 2.1\nPTY2 = 1.6")
    red = reduce_tyre(parse_tir(text), FZ)
    p = table1_coefficients()
    fz0 = p["FNOMIN"] * p["LFZO"]
    assert red.sigma == pytest.approx(2.1 * math.sin(2 * math.atan(FZ / (1.6 * fz0))) * 0.52 * 1.1)
    dfz = (FZ - fz0) / fz0
    want = FZ * 0.52 / p["FNOMIN"] * (p["QDZ1"] + p["QDZ2"] * dfz) * p["LTR"]
    assert red.trail == pytest.approx(want, rel=1e-12)
    k = -p["PKY1"] * fz0 * math.sin(2 * math.atan(FZ / (p["PKY2"] * fz0))) * p["LKY"]
    assert red.K_alpha == pytest.approx(k, rel=1e-12)  # PKY4 is ignored: the 2·atan form


@pytest.mark.parametrize("name", ["pac2002_185_80R14.tir", "mf61_fsae_obfuscated.tir"])
def test_public_files_parse_reduce_and_drive_both_models(dual, name):
    tir = read_tir(EXAMPLES / name)
    for model in (dual, get_model("whole_vehicle_7dof")):
        ps, red = apply_tyre(model.name, model.param_set(), tir)
        assert 1.0 < red.C < 2.0 and 0.5 < red.mu_y < 2.0 and red.E < 1.0
        assert 2e4 < red.K_alpha < 2e5 and 0.0 < red.trail < 0.1
        # with the file's shifts and E's asymmetry removed, the full MF is the reduced curve
        bare = tir.text
        for key in ("PHY1", "PHY2", "PVY1", "PVY2", "PEY3"):
            bare = "\n".join(
                f"{key} = 0" if ln.strip().upper().startswith(key + " ") else ln
                for ln in bare.splitlines()
            )
        slips = np.linspace(-10.0, 10.0, 9) * DEG
        np.testing.assert_allclose(
            mf_lateral_force(parse_tir(bare), slips, red.fz), red.force(slips), rtol=1e-9
        )
        assert {u["name"] for u in red.unrepresented} >= {"SHy", "SVy", "PEY3"}
    if name.startswith("pac2002"):
        assert red.formulation == "PAC2002" and red.sigma is not None
        assert red.fz_range == (190.0, 8550.0) and red.warnings == []
    else:
        assert red.formulation == "MF 6.1" and red.sigma is None  # LATERAL_STIFFNESS blank
        assert ps["sigma"] == model.param_set()["sigma"]
