"""Cold nodes: the model kernel is compiled once per cache folder, under a file lock.

Processes start together on an empty ``SHIMMY_CACHE_DIR`` with a compiler wrapper (``CC``) that
records each call and is slow on purpose, so every process asks for the kernel while the first
one is still compiling it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dynamics import csim
from dynamics.errors import CompileError
from tests.support.polling import poll

LOADER = r"""
import json, sys, time
from pathlib import Path
from dynamics import get_model
from dynamics.csim import load_library
from dynamics.simulate import steady_state
import numpy as np

model = get_model("dual_axle_9dof")
ready, go = Path(sys.argv[1]), Path(sys.argv[2])
ready.touch()
while not go.exists():
    time.sleep(0.01)
t0 = time.perf_counter()
lib = load_library(model)
waited = time.perf_counter() - t0
ps = model.param_set()
st = steady_state(model, model.excite(np.radians(2.0), ps)[None], model.pvec(ps, 60 / 3.6)[None],
                  t_min=3.0, t_max=3.0)
print(json.dumps({"path": str(lib.path), "waited": waited, "amp": st.amplitude.tolist()}))
"""


def _wrapper(tmp: Path, delay: float) -> Path:
    cc = tmp / "slow-cc"
    log = tmp / "cc-calls.log"
    gcc = csim._compiler()
    cc.write_text(f'#!/bin/sh\necho "$$" >> "{log}"\nsleep {delay}\nexec "{gcc}" "$@"\n')
    cc.chmod(0o755)
    return cc


def _env(tmp: Path, cc: Path) -> dict:
    return dict(os.environ, SHIMMY_CACHE_DIR=str(tmp / "cache"), CC=str(cc), SHIMMY_THREADS="1")


def _calls(tmp: Path) -> int:
    log = tmp / "cc-calls.log"
    return len(log.read_text().splitlines()) if log.exists() else 0


def test_cold_workers_compile_once_and_the_others_wait(tmp_path):
    cc = _wrapper(tmp_path, delay=2.0)
    n = 3
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", LOADER, str(tmp_path / f"ready{k}"), str(tmp_path / "go")],
            env=_env(tmp_path, cc),
            stdout=subprocess.PIPE,
            text=True,
        )
        for k in range(n)
    ]

    def all_ready() -> bool:
        assert all(p.poll() is None for p in procs), "a loader exited early"
        return all((tmp_path / f"ready{k}").exists() for k in range(n))

    poll(all_ready, timeout=120, interval=0.02, what="every loader to be ready")
    (tmp_path / "go").touch()  # all ask for the kernel at once

    out = [json.loads(p.communicate(timeout=180)[0]) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert _calls(tmp_path) == 1  # one compilation for three cold processes
    assert len({o["path"] for o in out}) == 1
    assert sorted(o["waited"] for o in out)[0] > 1.5  # nobody found it ready: all waited
    assert len({tuple(o["amp"][0]) for o in out}) == 1
    builds = (tmp_path / "cache" / csim.BUILD_LOG).read_text().splitlines()
    assert len(builds) == 1 and Path(out[0]["path"]).name in builds[0]


def test_a_killed_compiler_does_not_block_the_next(tmp_path):
    cc = _wrapper(tmp_path, delay=60.0)
    first = subprocess.Popen(
        [sys.executable, "-c", LOADER, str(tmp_path / "r0"), str(tmp_path / "go")],
        env=_env(tmp_path, cc),
        stdout=subprocess.DEVNULL,
        start_new_session=True,
    )
    (tmp_path / "go").touch()
    try:

        def compiling() -> bool:  # it holds the lock and sits in the slow compiler
            assert first.poll() is None, "the first loader exited early"
            return _calls(tmp_path) > 0

        poll(compiling, timeout=120, what="the slow compiler to start")
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()
    fast = _wrapper(tmp_path, delay=0.0)
    res = subprocess.run(
        [sys.executable, "-c", LOADER, str(tmp_path / "r1"), str(tmp_path / "go")],
        env=_env(tmp_path, fast),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert _calls(tmp_path) == 2  # the dead holder's lock was released by the kernel


def test_lock_wait_is_bounded(tmp_path, monkeypatch):
    monkeypatch.setenv("SHIMMY_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(csim, "LOCK_TIMEOUT_S", 0.3)
    lock = tmp_path / "k.lock"
    with csim._file_lock(lock):  # held here; a second holder must give up with a reason
        t0 = time.monotonic()
        with pytest.raises(CompileError, match="waited 0.3 s for another process compiling k"):
            with csim._file_lock(lock):
                pass
        assert 0.3 <= time.monotonic() - t0 < 5
    with csim._file_lock(lock, timeout=0.3):  # free again
        pass
