"""A live ``shimmy serve`` subprocess for system tests and the load benchmark: free port, own data
dir, start / stop / kill -9, the pids of its worker processes, and ``shimmy`` commands (users,
db) on the same job store."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import httpx

__all__ = ["LiveServer", "free_port", "child_pids", "worker_pids", "processes_with"]


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _proc_read(name: str) -> Iterator[tuple[int, bytes]]:
    """(pid, contents of /proc/PID/NAME) for every process that can be read (Linux)."""
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                yield int(d.name), (d / name).read_bytes()
            except OSError:
                continue


def child_pids(pid: int) -> list[int]:
    """Pids of the direct children of process ``pid`` (Linux /proc)."""
    out = []
    for child, stat in _proc_read("stat"):
        fields = stat.decode().rsplit(")", 1)[-1].split()
        if len(fields) > 1 and int(fields[1]) == pid:
            out.append(child)
    return sorted(out)


def worker_pids(server_pid: int) -> list[int]:
    """Pids of the job worker processes of a ``shimmy serve`` process (spawned children)."""
    found = []
    for c in child_pids(server_pid):
        try:
            cmd = Path(f"/proc/{c}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmd and b"resource_tracker" not in cmd:
            found.append(c)
    return found


@dataclass
class LiveServer:
    """``shimmy serve`` on 127.0.0.1:<free port> with its own data dir; start/stop/kill -9."""

    data_dir: Path
    env: dict[str, str] = field(default_factory=dict)
    port: int = 0
    proc: subprocess.Popen | None = None
    log_path: Path | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def _env(self) -> dict[str, str]:
        return {
            **os.environ,
            "SHIMMY_DATA_DIR": str(self.data_dir),
            "SHIMMY_THREADS": "1",
            **self.env,
        }

    @staticmethod
    def _cmd() -> list[str]:
        exe = Path(sys.executable).with_name("shimmy")
        return [str(exe)] if exe.exists() else [sys.executable, "-m", "app.cli"]

    def shimmy(self, *args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
        """``shimmy ARGS`` on this server's job store (its environment); output captured."""
        Path(self.data_dir).mkdir(parents=True, exist_ok=True)
        return subprocess.run(
            [*self._cmd(), *args],
            env=self._env(),
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    def add_user(self, name: str, admin: bool = False) -> str:
        """``shimmy users add NAME [--admin]``: the new user's API key."""
        out = self.shimmy("users", "add", name, *(["--admin"] if admin else []))
        if out.returncode != 0:
            raise RuntimeError(f"shimmy users add {name}: {out.stderr}")
        return out.stdout.strip()

    def start(self, timeout: float = 60.0) -> LiveServer:
        self.port = free_port()
        env = self._env()
        cmd = self._cmd()
        self.log_path = Path(self.data_dir) / f"server-{self.port}.log"
        Path(self.data_dir).mkdir(parents=True, exist_ok=True)
        log = open(self.log_path, "w")  # noqa: SIM115  (closed with the process)
        self.proc = subprocess.Popen(
            [
                *cmd,
                "serve",
                "--host",
                "127.0.0.1",
                "--port",
                str(self.port),
                "--log-level",
                "warning",
            ],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited ({self.proc.returncode}): {self.log()}")
            try:
                if httpx.get(self.url + "/healthz", timeout=1.0).status_code == 200:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        self.kill()
        raise RuntimeError(f"server did not come up in {timeout} s: {self.log()}")

    def log(self) -> str:
        return self.log_path.read_text()[-4000:] if self.log_path and self.log_path.exists() else ""

    def stop(self, timeout: float = 20.0) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self.proc = None

    def kill(self) -> None:
        """SIGKILL: the server dies without any clean-up."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)
        self.proc = None

    def __enter__(self) -> LiveServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def processes_with(marker: str) -> list[int]:
    """Pids of processes whose environment carries ``marker`` (the server and its workers)."""
    return [pid for pid, env in _proc_read("environ") if marker.encode() in env]
