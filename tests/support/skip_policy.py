"""Skip policy: under CI a skipped test fails the run unless the allow-list says why it may skip.

A green run must mean that every collected test ran. With ``CI`` set to a true value ("true",
"1", "yes"; ``.ci/run`` exports ``CI=true``) or ``SHIMMY_STRICT_SKIPS=1``, every skip (and every
xfail) is checked against ``tests/skip_allowlist.txt``; one that no entry allows turns the exit
status into 1 (tests failed) and is listed in the terminal summary with its reason.
``SHIMMY_STRICT_SKIPS=0`` switches the policy off, also under CI.

An allow-list line is ``NODEID-GLOB | REASON-GLOB | WHY``: the skipped test's node id must
match the first glob, the skip message the second (both :mod:`fnmatch`, case-sensitive), and
WHY (non-empty) states why this skip does not hide a defect of the project, e.g. a kernel that
refuses tmpfs mounts. Blank lines and lines starting with ``#`` are ignored. A malformed line or a
missing file is an error at start-up, so the list cannot silently allow nothing or everything.
``SHIMMY_SKIP_ALLOWLIST`` names another list (the policy's own tests use it).

Loaded by ``pytest_plugins`` in ``tests/conftest.py``; under pytest-xdist only the controlling
process applies it (the workers' reports reach it there).
"""

from __future__ import annotations

import fnmatch
import os
from dataclasses import dataclass
from pathlib import Path

import pytest

__all__ = [
    "ALLOWLIST",
    "PLUGIN_NAME",
    "AllowEntry",
    "SkipPolicy",
    "load_allowlist",
    "strict_skips",
    "pytest_configure",
]

#: Name under which the session's :class:`SkipPolicy` is registered with pytest.
PLUGIN_NAME = "shimmy-skip-policy"

#: The repository's allow-list of skips (see the module docstring for the format).
ALLOWLIST = Path(__file__).resolve().parents[1] / "skip_allowlist.txt"

_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


@dataclass(frozen=True)
class AllowEntry:
    """One allow-list line: node-id glob, skip-message glob, and why the skip is allowed."""

    nodeid: str
    reason: str
    why: str
    line: int

    def allows(self, nodeid: str, message: str) -> bool:
        return fnmatch.fnmatchcase(nodeid, self.nodeid) and fnmatch.fnmatchcase(
            message, self.reason
        )


def load_allowlist(path: Path | None = None) -> list[AllowEntry]:
    """Entries of the allow-list file (default: SHIMMY_SKIP_ALLOWLIST, else :data:`ALLOWLIST`);
    raises pytest.UsageError on a malformed line or a missing file."""
    path = Path(path or os.environ.get("SHIMMY_SKIP_ALLOWLIST") or ALLOWLIST)
    entries: list[AllowEntry] = []
    if not path.is_file():
        raise pytest.UsageError(f"skip allow-list {path} not found")
    for k, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        text = raw.strip()
        if not text or text.startswith("#"):
            continue
        parts = [p.strip() for p in text.split("|")]
        if len(parts) != 3 or not all(parts):
            raise pytest.UsageError(
                f"{path.name}:{k}: need 'NODEID-GLOB | REASON-GLOB | WHY', got {raw!r}"
            )
        entries.append(AllowEntry(parts[0], parts[1], parts[2], k))
    return entries


def strict_skips(environ: dict[str, str] | None = None) -> bool:
    """True if skips must be allow-listed: SHIMMY_STRICT_SKIPS decides, else CI."""
    env = os.environ if environ is None else environ
    own = env.get("SHIMMY_STRICT_SKIPS", "").strip().lower()
    if own in _TRUE | _FALSE:
        return own in _TRUE
    return env.get("CI", "").strip().lower() in _TRUE


def _skip_message(report) -> str:
    """The message of a skip (``longrepr`` is (file, line, 'Skipped: msg')) or of an xfail."""
    if getattr(report, "wasxfail", None) is not None:
        return f"xfail: {report.wasxfail}"
    lr = report.longrepr
    if isinstance(lr, tuple) and len(lr) == 3:
        msg = str(lr[2])
    else:
        msg = str(lr)
    return msg.removeprefix("Skipped: ")


class SkipPolicy:
    """Collects the skips of a session and judges them against the allow-list."""

    def __init__(self, entries: list[AllowEntry], strict: bool) -> None:
        self.entries = entries
        self.strict = strict
        self.allowed: list[tuple[str, str, AllowEntry]] = []
        self.refused: list[tuple[str, str]] = []

    def record(self, nodeid: str, message: str) -> None:
        entry = next((e for e in self.entries if e.allows(nodeid, message)), None)
        if entry is None:
            self.refused.append((nodeid, message))
        else:
            self.allowed.append((nodeid, message, entry))

    # ------------------------------------------------------------------ pytest hooks
    def pytest_runtest_logreport(self, report) -> None:
        if report.skipped:
            self.record(report.nodeid, _skip_message(report))

    def pytest_collectreport(self, report) -> None:
        if report.skipped:  # module-level pytest.skip / importorskip
            self.record(report.nodeid, _skip_message(report))

    def pytest_terminal_summary(self, terminalreporter) -> None:
        lines = self.summary_lines()
        if lines:
            terminalreporter.section(
                "skip policy", sep="-", bold=bool(self.refused and self.strict)
            )
            for ln in lines:
                terminalreporter.line(ln)

    @pytest.hookimpl(trylast=True)
    def pytest_sessionfinish(self, session) -> None:
        """Turn a passing exit status into 1 (tests failed) when a skip was refused."""
        if not (self.strict and self.refused):
            return
        if session.exitstatus in (pytest.ExitCode.OK, pytest.ExitCode.NO_TESTS_COLLECTED):
            session.exitstatus = pytest.ExitCode.TESTS_FAILED

    def summary_lines(self) -> list[str]:
        out = []
        if self.allowed:
            out.append(f"{len(self.allowed)} allow-listed skip(s):")
            out += [f"  {n}: {m} [allowed: {e.why}]" for n, m, e in self.allowed]
        if self.refused:
            verdict = "FAIL the run (CI)" if self.strict else "would fail under CI"
            out.append(f"{len(self.refused)} skip(s) not on tests/skip_allowlist.txt {verdict}:")
            out += [f"  {n}: {m}" for n, m in self.refused]
        return out


def pytest_configure(config) -> None:
    """Register the session's policy (not on xdist workers: the controller judges)."""
    if hasattr(config, "workerinput"):
        return
    config.pluginmanager.register(SkipPolicy(load_allowlist(), strict_skips()), PLUGIN_NAME)
