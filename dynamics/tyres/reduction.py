"""Reduction of a tyre property file to the models' lateral tyre, and its application.

Conditions: pure lateral slip, zero camber, nominal inflation pressure (dpi = 0), no turn slip
(ζ = 1), the file's scaling factors applied (a missing one is 1), evaluated at the **model's**
vertical load Fz, not at FNOMIN. Equation numbers: Pacejka, *Tire and Vehicle Dynamics*, 3rd ed.
(2012), section 4.3.2, the MF 6.1 set ("4.E.."); the MF-Tyre/MF-Swift 6.2 equation manual,
appendix 3 ("A3.."); MF 5.2 / PAC2002 uses the same numbers (2nd ed., 2006) where it agrees::

    F'z0 = LFZO·FNOMIN                                          (4.E1)
    dfz  = (Fz − F'z0)/F'z0                                     (4.E2a)
    C    = PCY1·LCY                                             (4.E21)
    μy   = (PDY1 + PDY2·dfz)·LMUY                               (4.E23)
    D    = μy·Fz                                                (4.E22)
    E    = (PEY1 + PEY2·dfz)·LEY,  E ≤ 1                        (4.E24)
    Kyα  = PKY1·F'z0·sin(PKY4·atan(Fz/(PKY2·F'z0)))·LKY         (4.E25; MF 5.2: PKY4 = 2)
    B    = Kyα/(C·D)                                            (4.E26)
    σ    = Kyα/Cy,  Cy = LATERAL_STIFFNESS·(1 + PCFY1·dfz + PCFY2·dfz²)   (A3.9, A3.10; MF 6.x)
    σ    = PTY1·sin(2·atan(Fz/(PTY2·F'z0)))·R0·LFZO·LSGAL       (MF 5.2 / PAC2002 σα)
    Dt0  = Fz·(R0/F'z0)·(QDZ1 + QDZ2·dfz)·LTR                   (4.E42; MF 5.2: R0/FNOMIN)
    Fy   = D·sin(C·atan(B·α − E·(B·α − atan(B·α))))             (4.E19, SHy = SVy = 0)

R0 = UNLOADED_RADIUS. Dt0 is the pneumatic trail at zero slip: t = Dt·cos(Ct·atan(..αt..)) (4.E33)
at αt = 0 with Dt = Dt0 (4.E43 at zero camber). TNO's files use ISO-W signs, PKY1 < 0 (positive
slip, negative force); the models take positive slip to a positive force, so Kyα and D enter by
their magnitude.

The models' force law is Pacejka-89 (Fz in kN, α in degrees; f = Fz/1000, f0 = F'z0/1000)::

    mf_C  = C
    mf_a1 = 1000·LMUY·PDY2/f0,  mf_a2 = 1000·LMUY·(PDY1 − PDY2)         a1·f² + a2·f = D
    mf_a3 = |PKY1|·F'z0·LKY·π/180,  mf_a4 = PKY4,  mf_a5 = 1/(PKY2·f0)
                                              a3·sin(a4·atan(a5·f)) = Kyα in N/deg
    mf_a6 = 0,  mf_a7 = LEY·PEY2/f0,  mf_a8 = LEY·(PEY1 − PEY2)       a6·f² + a7·f + a8 = E

so the model reproduces C, D, E and B at every load (the 7-DOF model's loads vary), and at its
own Fz exactly the reduced values. σ becomes ``sigma`` (both models), Dt0 the pneumatic trail
(``e`` of the dual axle, ``t_p`` of the 7-DOF model); the 7-DOF rear tyres keep their cornering
stiffness ratio ``mf_a3_rear/mf_a3``. Every other parameter keeps its value. The adhesion law of
the models (B*, C*, D* with μ) applies on top. What the models cannot represent (shifts SHy/SVy,
E's asymmetry PEY3, camber and pressure terms) is listed with its value in
:attr:`ReducedTyre.unrepresented`.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import ParameterError
from .tir import TirError, TirFile

__all__ = [
    "FAMILIES",
    "ReducedTyre",
    "QUANTITIES",
    "formulas",
    "mf_lateral_force",
    "reduce_tyre",
]


def formulas(family: str) -> dict[str, str]:
    """The reduction's formula of each quantity (C, μy, D, E, Kyα, B, σ, Dt0) for a family ("6"
    or "5.2"), as written in the module docstring with its equation number."""
    out: dict[str, str] = {}
    for line in (__doc__ or "").split("::")[1].splitlines():
        m = re.match(r"^    (\S+)\s+= (.+?)\s+(\(.+\))$", line)
        if not m or m.group(1) in ("F'z0", "dfz", "Fy"):
            continue
        sym, text, ref = m.groups()
        if sym == "σ" and ("PAC2002" in ref) != (family == "5.2"):
            continue
        out[sym] = f"{text} {ref}"
    return out


#: The reduced quantities: symbol, attribute of :class:`ReducedTyre` (SI), SI unit.
QUANTITIES: tuple[tuple[str, str, str], ...] = (
    ("C", "C", "-"),
    ("D", "D", "N"),
    ("E", "E", "-"),
    ("B", "B", "1/rad"),
    ("Kyα", "K_alpha", "N/rad"),
    ("σ", "sigma", "m"),
    ("Dt0", "trail", "m"),
)

#: Supported FITTYP values -> formulation family ("6" = MF 6.x, "5.2" = MF 5.2 / PAC2002).
FAMILIES: dict[int, tuple[str, str]] = {
    61: ("6", "MF 6.1"),
    62: ("6", "MF 6.2"),
    52: ("5.2", "MF 5.2"),
    6: ("5.2", "MF-Tyre 5.x"),
    21: ("5.2", "MF-Tyre 5.2"),
}
#: PROPERTY_FILE_FORMAT values read as MF 5.2 when a file gives no FITTYP.
_PAC2002 = ("PAC2002", "MF_05", "PAC_2002")
_SUPPORTED = (
    ", ".join(f"{k} ({v[1]})" for k, v in FAMILIES.items())
    + ", or PROPERTY_FILE_FORMAT = 'PAC2002'"
)
_DEG = math.pi / 180.0


@dataclass
class ReducedTyre:
    """A tyre file reduced at one vertical load (SI units).

    fz: load (N); C (-), D (N), E (-), B (1/rad), K_alpha (N/rad, magnitude), sigma (m) and
    trail (Dt0, m; None when the file lacks its coefficients), mu_y (-); coefficients: the
    Pacejka-89 parameters (mf_a1..mf_a8, mf_C) that give these values; unrepresented: what the
    models cannot take, with its value at fz; warnings: load outside FZMIN..FZMAX; notes: what
    the reader skipped and the defaults it used.
    """

    source: str
    fittyp: int | None
    formulation: str
    fz: float
    fnomin: float
    fz_range: tuple[float, float] | None
    C: float
    D: float
    E: float
    B: float
    K_alpha: float
    mu_y: float
    sigma: float | None
    trail: float | None
    coefficients: dict[str, float]
    unrepresented: list[dict] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def B_per_deg(self) -> float:
        """B of the models' law (1/deg)."""
        return self.B * _DEG

    def to_dict(self) -> dict:
        d = asdict(self)
        d["B_per_deg"] = self.B_per_deg
        return d

    def force(self, alpha_rad) -> np.ndarray:
        """Reduced lateral force (N) at slip angles ``alpha_rad`` (rad), load fz, μ = 1:
        (4.E19) with zero shifts, evaluated by the models' own law."""
        from ..laws import magic_formula

        c = self.coefficients
        coeffs = [c[f"mf_a{i}"] for i in range(1, 9)]
        a = np.atleast_1d(np.asarray(alpha_rad, dtype=float))
        return np.array([float(magic_formula(x, self.fz, coeffs, c["mf_C"], 1.0)) for x in a])


def _family(tir: TirFile) -> tuple[int | None, str, str]:
    if tir.has("FITTYP"):
        v = tir.raw("FITTYP")
        if isinstance(v, str) and v.strip().isdigit():  # a quoted number: FITTYP = '61'
            v = float(v)
        code = int(v) if isinstance(v, float) and v == int(v) else None
        if code not in FAMILIES:
            raise tir.error("FITTYP", f"unsupported value {v!r}; supported: {_SUPPORTED}")
        fam, name = FAMILIES[code]
        return code, fam, name
    fmt = tir.text_value("PROPERTY_FILE_FORMAT")
    if fmt is not None and fmt.upper() in _PAC2002:
        return None, "5.2", "PAC2002"
    if fmt is not None:
        raise tir.error("PROPERTY_FILE_FORMAT", f"unsupported {fmt!r}; supported: {_SUPPORTED}")
    raise TirError(tir.source, None, "FITTYP", f"missing; supported: {_SUPPORTED}")


def _scale(tir: TirFile, notes: list[str], *names: str) -> float:
    for n in names:
        if tir.has(n):
            return tir.number(n)
    notes.append(f"scaling factor {names[0]} absent: 1")
    return 1.0


def _positive(tir: TirFile, key: str, value: float, what: str) -> float:
    if not value > 0:
        raise tir.error(key, f"{what} must be > 0, got {value:g}")
    return value


@dataclass
class _Terms:
    """The file's pure-lateral terms at one load, in its own signs (the one evaluation of
    4.E1-4.E29 that both the reduction and the full curve use)."""

    code: int | None
    family: str
    name: str
    fnom: float
    fz0: float
    dfz: float
    c: float
    mu: float
    e: float
    k: float
    pky4: float
    shy: float
    svy: float
    pey3: float
    lmuy: float
    coeffs: dict[str, float]
    notes: list[str]


def _terms(tir: TirFile, fz: float) -> _Terms:
    if not (math.isfinite(fz) and fz > 0):
        raise ParameterError("Fz", f"vertical load must be finite and > 0 N, got {fz}")
    notes = list(tir.notes)
    code, fam, name = _family(tir)
    num = tir.number
    fnom = _positive(tir, "FNOMIN", num("FNOMIN"), "the nominal load")
    lfzo = _scale(tir, notes, "LFZO", "LFZ0")
    lcy, lmuy, ley = (_scale(tir, notes, k) for k in ("LCY", "LMUY", "LEY"))
    lky = _scale(tir, notes, "LKY", "LKYA")
    fz0 = _positive(tir, "LFZO", lfzo * fnom, "LFZO·FNOMIN")  # (4.E1)
    dfz = (fz - fz0) / fz0  # (4.E2a)
    c = _positive(tir, "PCY1", num("PCY1") * lcy, "C = PCY1·LCY")  # (4.E21)
    pdy1, pdy2 = num("PDY1"), num("PDY2", 0.0)
    mu = (pdy1 + pdy2 * dfz) * lmuy  # (4.E23)
    pey1, pey2 = num("PEY1", 0.0), num("PEY2", 0.0)
    e = (pey1 + pey2 * dfz) * ley  # (4.E24)
    pky1, pky2 = num("PKY1"), num("PKY2")
    pky4 = num("PKY4", 2.0) if fam == "6" else 2.0
    if fam == "6" and not tir.has("PKY4"):
        notes.append("PKY4 absent: 2 (the MF 5.2 form)")
    if pky2 == 0:
        raise tir.error("PKY2", "must not be 0 (Kyα = PKY1·F'z0·sin(PKY4·atan(Fz/(PKY2·F'z0))))")
    k = pky1 * fz0 * math.sin(pky4 * math.atan(fz / (pky2 * fz0))) * lky  # (4.E25)
    shy = (num("PHY1", 0.0) + num("PHY2", 0.0) * dfz) * num("LHY", 1.0)  # (4.E27)
    lmuy_p = 10.0 * lmuy / (1.0 + 9.0 * lmuy) if fam == "6" else lmuy  # (4.E8), A_mu = 10
    svy = fz * (num("PVY1", 0.0) + num("PVY2", 0.0) * dfz) * num("LVY", 1.0) * lmuy_p  # (4.E29)
    s_mu = -1.0 if mu < 0 else 1.0
    s_k = -1.0 if k < 0 else 1.0
    f0 = fz0 / 1000.0
    coeffs = {
        "mf_C": c,
        "mf_a1": 1000.0 * lmuy * s_mu * pdy2 / f0,
        "mf_a2": 1000.0 * lmuy * s_mu * (pdy1 - pdy2),
        "mf_a3": s_k * pky1 * fz0 * lky * _DEG,
        "mf_a4": pky4,
        "mf_a5": 1.0 / (pky2 * f0),
        "mf_a6": 0.0,
        "mf_a7": ley * pey2 / f0,
        "mf_a8": ley * (pey1 - pey2),
    }
    return _Terms(
        code,
        fam,
        name,
        fnom,
        fz0,
        dfz,
        c,
        mu,
        e,
        k,
        pky4,
        shy,
        svy,
        num("PEY3", 0.0),
        lmuy,
        coeffs,
        notes,
    )


def reduce_tyre(tir: TirFile, fz: float) -> ReducedTyre:
    """Reduce ``tir`` at the vertical load ``fz`` (N); see the module docstring for the
    formulas. Raises TirError naming the key (and line) of a missing or unusable value, or the
    reduced value that comes out non-finite."""
    try:
        red = _reduce(tir, fz)
    except (ZeroDivisionError, OverflowError) as exc:
        raise TirError(tir.source, None, None, f"the reduction fails: {exc}") from None
    values = {k: getattr(red, k) for k in ("C", "D", "E", "B", "K_alpha", "sigma", "trail")}
    for name, v in {**values, **red.coefficients}.items():
        if v is not None and not math.isfinite(v):
            raise TirError(tir.source, None, name, f"the reduction gives a non-finite value {v}")
    return red


def _reduce(tir: TirFile, fz: float) -> ReducedTyre:
    t = _terms(tir, fz)
    notes, num, coeffs = t.notes, tir.number, dict(t.coeffs)
    mu_y = _positive(tir, "PDY1", abs(t.mu), "the friction coefficient μy at Fz")
    if t.mu < 0:
        notes.append("μy < 0 in the file's sign convention: its magnitude is used")
    k_alpha = _positive(tir, "PKY1", abs(t.k), "the cornering stiffness Kyα at Fz")
    if t.k > 0:
        notes.append("Kyα > 0: the file does not use TNO's ISO-W sign (PKY1 < 0); magnitude used")
    d = mu_y * fz  # (4.E22)
    b = k_alpha / (t.c * d)  # (4.E26)
    e = t.e
    if e > 1.0:
        notes.append(f"E = {e:.4g} > 1 at Fz: clipped to 1 as the MF does, at every load")
        e = 1.0
        coeffs.update(mf_a7=0.0, mf_a8=1.0)

    r0 = num("UNLOADED_RADIUS") if tir.has("UNLOADED_RADIUS") else None
    lfzo = t.fz0 / t.fnom
    sigma = _sigma(tir, t.family, fz, t.fz0, t.dfz, k_alpha, r0, lfzo, notes)
    trail = None
    if tir.has("QDZ1") and r0 is not None:
        ltr = _scale(tir, notes, "LTR")
        ref = t.fz0 if t.family == "6" else t.fnom
        trail = fz * (r0 / ref) * (num("QDZ1") + num("QDZ2", 0.0) * t.dfz) * ltr  # (4.E42)
    else:
        notes.append("trail: QDZ1 or UNLOADED_RADIUS absent; the model keeps its trail")
    if tir.has("INFLPRES") and tir.has("NOMPRES") and num("INFLPRES") != num("NOMPRES"):
        notes.append("evaluated at NOMPRES (nominal pressure); INFLPRES ignored")

    fz_range = None
    if tir.has("FZMIN") and tir.has("FZMAX"):
        fz_range = (num("FZMIN"), num("FZMAX"))
    warnings = []
    if fz_range and not fz_range[0] <= fz <= fz_range[1]:
        warnings.append(
            f"the model's load Fz = {fz:.6g} N lies outside the file's FZMIN..FZMAX = "
            f"{fz_range[0]:.6g}..{fz_range[1]:.6g} N: the reduction extrapolates the fit"
        )
    return ReducedTyre(
        source=tir.source,
        fittyp=t.code,
        formulation=t.name,
        fz=float(fz),
        fnomin=t.fnom,
        fz_range=fz_range,
        C=t.c,
        D=d,
        E=e,
        B=b,
        K_alpha=k_alpha,
        mu_y=mu_y,
        sigma=sigma,
        trail=trail,
        coefficients=coeffs,
        unrepresented=_unrepresented(tir, t, fz),
        warnings=warnings,
        notes=notes,
    )


def _sigma(tir, fam, fz, fz0, dfz, k_alpha, r0, lfzo, notes) -> float | None:
    num = tir.number
    if fam == "6":
        if not tir.has("LATERAL_STIFFNESS"):
            notes.append("σ: LATERAL_STIFFNESS absent; the model keeps its relaxation length")
            return None
        cy = num("LATERAL_STIFFNESS") * (1.0 + num("PCFY1", 0.0) * dfz + num("PCFY2", 0.0) * dfz**2)
        return k_alpha / _positive(tir, "LATERAL_STIFFNESS", cy, "the lateral stiffness Cy at Fz")
    if not (tir.has("PTY1") and tir.has("PTY2")) or r0 is None:
        notes.append("σ: PTY1, PTY2 or UNLOADED_RADIUS absent; the model keeps its σ")
        return None
    lsgal = _scale(tir, notes, "LSGAL")
    pty2 = num("PTY2")
    if pty2 == 0:
        raise tir.error("PTY2", "must not be 0")
    return abs(num("PTY1") * math.sin(2.0 * math.atan(fz / (pty2 * fz0))) * r0 * lfzo * lsgal)


#: Terms the models do not represent: key -> why (reported when non-zero).
_CAMBER = ("PDY3", "PEY4", "PEY5", "PKY3", "PKY5", "PKY6", "PKY7", "PHY3", "PVY3", "PVY4")
_PRESSURE = ("PPY1", "PPY2", "PPY3", "PPY4", "PPY5", "PPZ1")


def _unrepresented(tir: TirFile, t: _Terms, fz: float) -> list[dict]:
    num = tir.number
    out: list[dict] = []
    sht = num("QHZ1", 0.0) + num("QHZ2", 0.0) * t.dfz
    for name, value, unit, why in (
        ("SHy", t.shy, "rad", "horizontal shift (4.E27): the models' force is odd in α"),
        ("SVy", t.svy, "N", "vertical shift (4.E29): the models' force is zero at zero slip"),
        ("SHt", sht, "rad", "trail shift (4.E35): Dt0 is the trail at αt = 0"),
        ("PEY3", t.pey3, "-", "E's asymmetry: E(±α) = E·(1 ∓ PEY3); E is used"),
    ):
        if value != 0:
            out.append({"name": name, "value": value, "unit": unit, "reason": why})
    for keys, why in ((_CAMBER, "camber term (zero camber)"), (_PRESSURE, "pressure term")):
        for k in keys:
            if tir.has(k) and num(k) != 0:
                out.append({"name": k, "value": num(k), "unit": "-", "reason": why})
    return out


def mf_lateral_force(tir: TirFile, alpha_rad, fz: float) -> np.ndarray:
    """The file's pure-lateral force (N) at slip angles ``alpha_rad`` (rad) and load ``fz``
    (N): (4.E19) with its shifts SHy, SVy and PEY3, zero camber, nominal pressure, E ≤ 1 (4.E24);
    its sign turned to the models' convention (positive slip, positive force)."""
    t = _terms(tir, fz)
    a = np.atleast_1d(np.asarray(alpha_rad, dtype=float))
    ay = a + t.shy  # (4.E20)
    e = np.minimum(t.e * (1.0 - t.pey3 * np.sign(ay)), 1.0)
    d = t.mu * fz
    x = t.k / (t.c * d) * ay
    fy = d * np.sin(t.c * np.arctan(x - e * (x - np.arctan(x)))) + t.svy  # (4.E19)
    return fy if t.k > 0 else -fy
