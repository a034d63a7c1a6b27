"""The .tir reader: syntax, units, and bad input as a clear error (fuzzed with hypothesis)."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dynamics.tyres import TirError, parse_tir, read_tir, reduce_tyre

GOOD = """[MDI_HEADER]
FILE_TYPE = 'tir'
! a comment line
[UNITS]
LENGTH = 'meter'
FORCE = 'newton'
ANGLE = 'radians'
[MODEL]
FITTYP = 61                $ Magic Formula version
TYRESIDE = 'LEFT $ not a comment'
[DIMENSION]
UNLOADED_RADIUS = 0.31
[SHAPE]
{radial width}
 1.0 0.0
 0.9 1.0
[VERTICAL]
FNOMIN = 4000
[LATERAL_COEFFICIENTS]
PCY1 = 1.3
PDY1 = 0.9
PDY2 = -0.1
PEY1 = -0.5
PKY1 = -15.0
PKY2 = 1.7
"""


def _error(text: str) -> TirError:
    with pytest.raises(TirError) as exc:
        reduce_tyre(parse_tir(text, "x.tir"), 4000.0)
    return exc.value


def test_syntax_comments_strings_and_tables():
    tir = parse_tir(GOOD, "good.tir")
    assert tir.text_value("TYRESIDE") == "LEFT $ not a comment"
    assert tir.number("FITTYP") == 61 and tir.entries["PKY2"].line == 25
    assert any("[SHAPE] table block at line 14 (2 rows) skipped" in n for n in tir.notes)
    red = reduce_tyre(tir, 4000.0)
    assert red.C == 1.3 and red.mu_y == pytest.approx(0.9)  # at FNOMIN dfz = 0
    assert red.K_alpha == pytest.approx(15.0 * 4000.0 * math.sin(2.0 * math.atan(1.0 / 1.7)))


def test_units_convert_and_unknown_unit_names_its_line():
    mm = GOOD.replace("'meter'", "'mm'").replace("= 0.31", "= 310")
    assert parse_tir(mm).number("UNLOADED_RADIUS") == pytest.approx(0.31)
    kn = GOOD.replace("'newton'", "'kN'").replace("= 4000", "= 4")
    assert parse_tir(kn).number("FNOMIN") == pytest.approx(4000.0)
    deg = GOOD.replace("'radians'", "'deg'").replace("= -15.0", "= -0.2617993877991494")
    assert parse_tir(deg).number("PKY1") == pytest.approx(-15.0)
    e = _error(GOOD.replace("'meter'", "'furlong'"))
    assert (e.line, e.key) == (5, "LENGTH") and "unknown unit 'furlong'" in str(e)


@pytest.mark.parametrize(
    "text, line, key, words",
    [
        ("hello world\n", 1, None, "not a .tir file"),
        ("", None, None, "not a .tir file"),
        ("\x00\x01binary", None, None, "binary"),
        (GOOD.replace("'tir'", "'tbl'"), 2, "FILE_TYPE", "not a .tir file"),
        (GOOD.replace("PKY1 = -15.0\n", ""), None, "PKY1", "missing"),
        (GOOD.replace("PKY1 = -15.0", "PKY1 ="), 24, "PKY1", "has no value"),
        (GOOD.replace("FITTYP = 61", "FITTYP = 5"), 9, "FITTYP", "supported: 61 (MF 6.1)"),
        (GOOD.replace("PDY1 = 0.9", "PDY1 = nan"), 21, "PDY1", "finite"),
        (GOOD.replace("PDY1 = 0.9", "PDY1 = 0.9.1"), 21, "PDY1", "not a number"),
        (GOOD.replace("[VERTICAL]\n", "[VERTICAL]\n[EMPTY]\n"), 17, "VERTICAL", "empty section"),
        (GOOD.replace("PDY2 = -0.1", "PDY2 = -0.1\nPDY2 = 0"), 23, "PDY2", "given twice"),
        (GOOD.replace("FNOMIN = 4000", "FNOMIN = -4000"), 18, "FNOMIN", "must be > 0"),
        (GOOD.replace("PKY2 = 1.7", "PKY2 = 0"), 25, "PKY2", "must not be 0"),
        (GOOD + "just words\n", 26, "LATERAL_COEFFICIENTS", "cannot read line"),
    ],
)
def test_bad_input_is_a_clear_error(text, line, key, words):
    e = _error(text)
    assert (e.line, e.key) == (line, key) and words in str(e), str(e)
    assert str(e).startswith("x.tir")


def test_unsupported_fittyp_names_the_supported_ones():
    msg = str(_error(GOOD.replace("FITTYP = 61", "FITTYP = 99")))
    for name in ("61 (MF 6.1)", "62 (MF 6.2)", "52 (MF 5.2)", "PAC2002"):
        assert name in msg
    quoted = GOOD.replace("FITTYP = 61", "FITTYP = '62'")
    assert reduce_tyre(parse_tir(quoted), 4000.0).formulation == "MF 6.2"
    pac = GOOD.replace("FITTYP = 61", "PROPERTY_FILE_FORMAT = 'PAC2002'")
    assert reduce_tyre(parse_tir(pac), 4000.0).formulation == "PAC2002"


def test_read_tir_names_a_missing_file(tmp_path):
    with pytest.raises(TirError, match="cannot read"):
        read_tir(tmp_path / "none.tir")
    (tmp_path / "latin.tir").write_bytes(GOOD.replace("LEFT", "GAUCHE é").encode("latin-1"))
    assert read_tir(tmp_path / "latin.tir").source == "latin.tir"


_FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@_FUZZ
@given(st.text(max_size=400))
def test_fuzz_any_text_reads_or_fails_clearly(text):
    try:
        tir = parse_tir(text)
    except TirError:
        return
    try:
        reduce_tyre(tir, 4000.0)
    except TirError:
        pass


_TOKENS = st.sampled_from(
    [
        "",
        " ",
        "=",
        "'",
        "$",
        "!",
        "[",
        "]",
        "{",
        "}",
        "nan",
        "-inf",
        "1e400",
        "1e-400",
        "0",
        "-0.0",
        "FITTYP",
        "PKY2",
        "[UNITS]",
        "LENGTH = 'mm'",
        "ANGLE = 'deg'",
        "\n",
        "\t",
        "é",
    ]
)


@_FUZZ
@given(
    st.lists(st.tuples(st.integers(0, 40), st.lists(_TOKENS, max_size=4).map("".join)), max_size=6),
    st.floats(allow_nan=True, allow_infinity=True),
)
def test_fuzz_mutated_file_reduces_or_fails_clearly(edits, value):
    lines = GOOD.splitlines()
    for at, piece in edits:
        i = at % (len(lines) + 1)
        lines.insert(i, piece) if at % 2 else lines.__setitem__(min(i, len(lines) - 1), piece)
    lines.append(f"PKY4 = {value!r}")
    try:
        tir = parse_tir("\n".join(lines))
        red = reduce_tyre(tir, 4000.0)
    except TirError:
        return
    for v in (red.C, red.D, red.E, red.B, red.K_alpha, *red.coefficients.values()):
        assert v == v and abs(v) != float("inf")
