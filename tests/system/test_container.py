"""The container image: ``scripts/container-test`` builds the Dockerfile with buildah, runs the
image's server and checks /healthz, the HEALTHCHECK command, a real sweep against the host's CLI
and the non-root user. Skipped, with the script's reason, only when buildah cannot be installed
(the script's exit status 77); any other non-zero status fails."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "container-test"
SKIP_STATUS = 77  # scripts/container-test: buildah cannot be installed
TIMEOUT_S = 1800  # a new machine takes about 5 min


@pytest.mark.container
def test_container_image_builds_and_serves(capsys):
    host_shimmy = Path(sys.executable).with_name("shimmy")
    proc = subprocess.Popen(
        [str(SCRIPT)],
        cwd=ROOT,
        env={**os.environ, "SHIMMY_HOST_SHIMMY": str(host_shimmy)},
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        out, _ = proc.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        # SIGTERM to the script's group (a running buildah too): its trap stops the server,
        # which runs in a session of its own, and removes the container.
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            out, _ = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, _ = proc.communicate()
        pytest.fail(f"scripts/container-test took over {TIMEOUT_S} s:\n{out[-6000:]}")
    lines = out.strip().splitlines()
    if proc.returncode == SKIP_STATUS:
        reason = next((ln for ln in lines if "SKIP:" in ln), "exit status 77")
        pytest.skip(reason.split("SKIP:", 1)[1].strip())
    assert proc.returncode == 0, "\n".join(lines[-60:])
    # The measurements (image size, build time) belong in the CI log even when the test passes.
    with capsys.disabled():
        for ln in lines:
            if " MB" in ln or "PASS:" in ln or "installed in" in ln or "base image made" in ln:
                print(f"\n{ln}", end="")
        print()
