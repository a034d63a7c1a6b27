"""Settings: declared once; from_env, the module docstring and README's table follow from the
declarations."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import app.service.settings as settings_module
from app.service.settings import ConfigError, Settings, markdown_table

README = Path(__file__).resolve().parents[2] / "README.md"


def _readme_table() -> str:
    text = README.read_text()
    m = re.search(r"<!-- settings table: begin -->\n(.*?)<!-- settings table: end -->", text, re.S)
    assert m, "README has no generated settings table"
    return m.group(1)


def test_readme_table_is_the_generated_one():
    assert _readme_table() == markdown_table()


def _documented() -> list[tuple[str, str]]:
    """(variable, setting) of every README row."""
    return re.findall(r"^\| `([A-Z_]+)` \| `([a-z_]+)` \|", _readme_table(), re.M)


def test_every_documented_variable_is_read():
    rows = _documented()
    assert len(rows) == len(set(rows)) >= 12
    base = Settings.from_env({})
    assert base == Settings()  # an empty environment gives the declared defaults
    special = {  # variables that are no numbers: a value and how it reads back
        "SHIMMY_DATA_DIR": ("/srv/shimmy", "/srv/shimmy"),
        "DATABASE_URL": ("sqlite:///x.db", "sqlite:///x.db"),
        "SHIMMY_SYNC_LIMITS": ("sweep=3", "{'sweep': 3}"),
        "SHIMMY_ALLOW_UNAUTHENTICATED": ("yes", "True"),
        "SHIMMY_CORS_ORIGINS": (
            "https://a.example, http://b:8080/",
            "('https://a.example', 'http://b:8080')",
        ),
    }
    for var, name in rows:
        value, shown = special.get(var, ("7", None))
        got = getattr(Settings.from_env({var: value}), name)
        assert got != getattr(base, name), var
        assert str(got) in (shown, value, "7.0"), (var, got)
        assert var in settings_module.__doc__


def test_overrides_win_and_bad_values_name_their_variable():
    s = Settings.from_env({"SHIMMY_WORKERS": "3"}, workers=5)
    assert s.workers == 5
    for var, _ in _documented():
        if var in ("SHIMMY_DATA_DIR", "DATABASE_URL"):
            continue
        with pytest.raises(ConfigError, match=var):
            Settings.from_env({var: "-1" if var != "SHIMMY_SYNC_LIMITS" else "sweep=x"})
