"""The CI skip policy (tests/support/skip_policy.py) and scripts/setup under CI, end to end.

Each case runs a real ``python -m pytest`` on a throw-away suite with the policy plugin and its
own allow-list, and checks the exit status a CI runner sees. scripts/setup runs on a copy of the
repository's scripts with stub ``dpkg``/``apt-get``/``id`` first on PATH, so no package is touched.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.skip_policy import AllowEntry, load_allowlist, strict_skips

REPO = Path(__file__).resolve().parents[2]

SUITE = {
    "test_a.py": (
        "import pytest\n"
        "def test_runs():\n    assert 1 + 1 == 2\n"
        "def test_needs_mount():\n    pytest.skip('mount not permitted here: EPERM')\n"
    ),
}
MODULE_SKIP = {
    "test_b.py": (
        "import pytest\n"
        "pytest.skip('needs /usr/bin/chromium', allow_module_level=True)\n"
        "def test_page():\n    pass\n"
    ),
}
ALLOW_MOUNT = "test_a.py::test_needs_mount | mount not permitted here: * | kernel refuses mounts\n"


def _run(tmp_path: Path, files: dict[str, str], allow: str, env: dict[str, str], *args: str):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "allow.txt").write_text("# test allow-list\n" + allow)
    full = {k: v for k, v in os.environ.items() if k not in ("CI", "SHIMMY_STRICT_SKIPS")}
    full |= {"PYTHONPATH": str(REPO), "SHIMMY_SKIP_ALLOWLIST": str(tmp_path / "allow.txt")}
    full["PYTEST_DISABLE_PLUGIN_AUTOLOAD"] = "1"  # no schemathesis/hypothesis start-up cost
    full |= env
    cmd = [sys.executable, "-m", "pytest", "-p", "tests.support.skip_policy", "-q", "-rs"]
    cmd += ["-p", "no:cacheprovider", *args]
    return subprocess.run(cmd, cwd=tmp_path, env=full, capture_output=True, text=True, timeout=120)


def test_a_skip_fails_a_ci_run_unless_allow_listed(tmp_path):
    r = _run(tmp_path, SUITE, "", {"CI": "true"})
    assert r.returncode == 1, r.stdout
    assert "1 passed, 1 skipped" in r.stdout
    assert "skip(s) not on tests/skip_allowlist.txt FAIL the run (CI)" in r.stdout
    assert "test_a.py::test_needs_mount: mount not permitted here: EPERM" in r.stdout
    ok = _run(tmp_path, SUITE, ALLOW_MOUNT, {"CI": "true"})
    assert ok.returncode == 0, ok.stdout
    assert "1 allow-listed skip(s)" in ok.stdout and "[allowed: kernel refuses mounts]" in ok.stdout


def test_the_reason_must_match_too(tmp_path):
    other = SUITE["test_a.py"].replace("mount not permitted here: EPERM", "needs root")
    r = _run(tmp_path, {"test_a.py": other}, ALLOW_MOUNT, {"CI": "true"})
    assert r.returncode == 1, r.stdout
    assert "test_a.py::test_needs_mount: needs root" in r.stdout


def test_module_level_skips_and_xdist_workers_are_judged(tmp_path):
    r = _run(tmp_path, MODULE_SKIP, "", {"CI": "true"})
    assert r.returncode == 1, r.stdout
    assert "test_b.py: needs /usr/bin/chromium" in r.stdout
    both = SUITE | MODULE_SKIP
    r = _run(tmp_path, both, ALLOW_MOUNT, {"CI": "true"}, "-p", "xdist.plugin", "-n", "2")
    assert r.returncode == 1, r.stdout  # the controller sees the workers' skips
    assert "test_b.py: needs /usr/bin/chromium" in r.stdout
    assert "1 allow-listed skip(s)" in r.stdout


def test_outside_ci_skips_only_warn(tmp_path):
    r = _run(tmp_path, SUITE, "", {})
    assert r.returncode == 0, r.stdout
    assert "would fail under CI" in r.stdout
    assert _run(tmp_path, SUITE, "", {"CI": "true", "SHIMMY_STRICT_SKIPS": "0"}).returncode == 0
    assert _run(tmp_path, SUITE, "", {"SHIMMY_STRICT_SKIPS": "1"}).returncode == 1


def test_a_malformed_allow_list_is_a_usage_error(tmp_path):
    r = _run(tmp_path, SUITE, "test_a.py::* | no reason given\n", {"CI": "true"})
    assert r.returncode == pytest.ExitCode.USAGE_ERROR, r.stdout + r.stderr
    assert "need 'NODEID-GLOB | REASON-GLOB | WHY'" in r.stderr


def test_strictness_and_the_repository_allow_list():
    assert strict_skips({"CI": "true"}) and strict_skips({"CI": "1"})
    assert not strict_skips({}) and not strict_skips({"CI": "false"})
    assert not strict_skips({"CI": "true", "SHIMMY_STRICT_SKIPS": "0"})
    entries = load_allowlist()
    assert entries and all(isinstance(e, AllowEntry) and e.why for e in entries)
    # what the list allows: kernel refusals; what it does not: missing packages or services
    allowed = [
        ("tests/system/test_faults.py::test_x", "mount not permitted here: EPERM"),
        (
            "tests/system/test_multinode.py::test_x",
            "no network namespaces here: 'ip netns add p' failed: x",
        ),
    ]
    refused = [
        ("tests/system/test_web_browser.py", "needs /usr/bin/chromium (apt-get install chromium)"),
        (
            "tests/system/test_service_postgres.py::test_x",
            "DATABASE_URL_TEST not set (no PostgreSQL server)",
        ),
        ("tests/system/test_faults.py::test_x", "needs root to mount a tmpfs"),
        (
            "tests/system/test_multinode.py::test_x",
            "no network namespaces here: iproute2 ('ip') is not installed",
        ),
        ("tests/system/test_container.py::test_x", "buildah cannot be installed"),
    ]
    for nodeid, msg in allowed:
        assert any(e.allows(nodeid, msg) for e in entries), (nodeid, msg)
    for nodeid, msg in refused:
        assert not any(e.allows(nodeid, msg) for e in entries), (nodeid, msg)


# ----------------------------------------------------------------------------- scripts/setup
def _stub(bindir: Path, name: str, body: str) -> None:
    p = bindir / name
    p.write_text(f"#!/bin/sh\n{body}\n")
    p.chmod(0o755)


@pytest.mark.parametrize("ci", ["true", ""])
def test_setup_fails_under_ci_when_a_package_cannot_be_installed(tmp_path, ci):
    root = tmp_path / "repo"
    (root / "scripts").mkdir(parents=True)
    shutil.copy(REPO / "scripts" / "setup", root / "scripts" / "setup")
    venv_py = root / ".venv" / "bin" / "python"
    venv_py.parent.mkdir(parents=True)
    _stub(venv_py.parent, "python", "exit 0")  # pip install: nothing to do here
    bindir = tmp_path / "bin"
    bindir.mkdir()
    _stub(bindir, "dpkg", "exit 1")  # every package missing
    _stub(bindir, "apt-get", 'echo "E: Unable to locate package $*" >&2; exit 100')
    _stub(bindir, "id", "echo 0")
    env = {**os.environ, "PATH": f"{bindir}:{os.environ['PATH']}", "CI": ci}
    env["SHIMMY_TEST_SETUP"] = "1"
    r = subprocess.run(
        ["bash", str(root / "scripts" / "setup")],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert "setup: installing gcc python3-venv postgresql chromium iproute2" in r.stderr
    assert "setup: apt-get install gcc python3-venv postgresql chromium iproute2" in r.stderr
    assert " failed\n" in r.stderr
    if ci:
        assert r.returncode == 1, r.stderr
        assert "CI: needed system packages missing: gcc python3-venv postgresql" in r.stderr
    else:  # a developer's machine: warn and go on (those tests will skip)
        assert r.returncode == 0, r.stderr
        assert "still missing" in r.stderr
