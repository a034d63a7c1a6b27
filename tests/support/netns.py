"""A multi-host Dask cluster on one machine: Linux network namespaces on a private bridge.

Layout (``tag`` is random per cluster, so concurrent runs never collide)::

    TAG-br   the bridge namespace: bridge br0 and one veth end per host (no address)
    TAG-s    scheduler host, 10.231.0.1/24 on eth0  (the client runs here too)
    TAG-n1   node 1,         10.231.0.11/24 on eth0, own SHIMMY_CACHE_DIR
    TAG-n2   node 2,         10.231.0.12/24 on eth0, own SHIMMY_CACHE_DIR

No namespace has a default route and the host's own network stack is not touched (no address,
route or interface is added to it), so every packet stays on the bridge the cluster made. The
scheduler and workers are started with the README's commands (read from README.md, multi-node
steps 2 and 3), prefixed by ``ip netns exec NS``.
Every process carries ``SHIMMY_NETNS_TAG=TAG`` in its environment; :meth:`NetnsCluster.close`
kills what runs in the namespaces, deletes them and reports anything left behind.
"""

from __future__ import annotations

import os
import re
import secrets
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.support.server import processes_with

__all__ = ["NetnsCluster", "netns_unavailable", "readme_commands", "REPO", "SUBNET"]

REPO = Path(__file__).resolve().parents[2]
SUBNET = "10.231.0"


def readme_commands() -> tuple[list[str], list[str]]:
    """The scheduler and worker commands of the README's multi-node steps 2 and 3, as argv
    lists (the worker's may start with ``NAME=VALUE`` environment settings)."""
    text = (REPO / "README.md").read_text()
    sched = re.search(r"Start a scheduler on one node: `([^`]+)`", text)
    worker = re.search(r"Start workers, one single-threaded process per core[^`]*`([^`]+)`", text)
    if not (sched and worker):
        raise RuntimeError("README.md: multi-node steps 2 and 3 not found")
    return shlex.split(sched.group(1)), shlex.split(worker.group(1))


SCHEDULER_CMD, WORKER_CMD = readme_commands()
SCHED_PORT = int(SCHEDULER_CMD[SCHEDULER_CMD.index("--port") + 1])


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=30)


def netns_unavailable() -> str | None:
    """Why namespaces with a bridge and veth pairs cannot be made here (None: they can)."""
    if not sys.platform.startswith("linux"):
        return "network namespaces need Linux"
    if os.geteuid() != 0:
        return "creating network namespaces needs root"
    if shutil.which("ip") is None:
        return "iproute2 ('ip') is not installed"
    probe = f"shmprobe{secrets.token_hex(3)}"
    try:
        for args in (
            ("netns", "add", probe),
            ("-n", probe, "link", "add", "br0", "type", "bridge"),
            ("-n", probe, "link", "add", "va", "type", "veth", "peer", "name", "vb"),
        ):
            res = _ip(*args, check=False)
            if res.returncode != 0:
                return f"'ip {' '.join(args)}' failed: {res.stderr.strip()}"
    finally:
        _ip("netns", "del", probe, check=False)
    return None


class NetnsCluster:
    """Scheduler and ``nodes`` worker hosts in namespaces of their own (see module doc)."""

    def __init__(self, root: Path, nodes: int = 2) -> None:
        self.root = Path(root)
        self.tag = f"shm{secrets.token_hex(3)}"
        self.bridge = f"{self.tag}-br"
        self.hosts = {"sched": f"{self.tag}-s"} | {
            f"node{k}": f"{self.tag}-n{k}" for k in range(1, nodes + 1)
        }
        self.addr = {"sched": f"{SUBNET}.1"} | {
            f"node{k}": f"{SUBNET}.{10 + k}" for k in range(1, nodes + 1)
        }
        self.logs = self.root / "logs"
        self._procs: list[subprocess.Popen] = []
        self._made: list[str] = []

    @property
    def scheduler_address(self) -> str:
        return f"tcp://{self.addr['sched']}:{SCHED_PORT}"

    def cache_dir(self, host: str) -> Path:
        """The host's own kernel cache (a node-local disk)."""
        return self.root / host / "cache"

    def env(self, host: str, **extra: str) -> dict:
        """Environment of a process on ``host``: its cache folder and the cluster tag."""
        env = dict(os.environ)
        env.update(SHIMMY_CACHE_DIR=str(self.cache_dir(host)), SHIMMY_NETNS_TAG=self.tag)
        env.update(extra)
        return env

    # -- network --------------------------------------------------------------------------
    def up(self) -> NetnsCluster:
        """Create the namespaces, the bridge and one veth pair per host."""
        self.logs.mkdir(parents=True, exist_ok=True)
        _ip("netns", "add", self.bridge)
        self._made.append(self.bridge)
        _ip("-n", self.bridge, "link", "add", "br0", "type", "bridge")
        _ip("-n", self.bridge, "link", "set", "br0", "up")
        for k, (host, ns) in enumerate(self.hosts.items()):
            _ip("netns", "add", ns)
            self._made.append(ns)
            port = f"p{k}"
            _ip(
                "-n",
                self.bridge,
                "link",
                "add",
                port,
                "type",
                "veth",
                "peer",
                "name",
                "eth0",
                "netns",
                ns,
            )
            _ip("-n", self.bridge, "link", "set", port, "master", "br0", "up")
            _ip("-n", ns, "addr", "add", f"{self.addr[host]}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")
            _ip("-n", ns, "link", "set", "lo", "up")
            self.cache_dir(host).mkdir(parents=True, exist_ok=True)
        return self

    def link_down(self, host: str) -> None:
        """Take the host's network away (its veth goes down)."""
        _ip("-n", self.hosts[host], "link", "set", "eth0", "down")

    # -- processes ------------------------------------------------------------------------
    def argv(self, host: str, argv: list[str]) -> list[str]:
        return ["ip", "netns", "exec", self.hosts[host], *argv]

    def start(self, host: str, argv: list[str], name: str, **env: str) -> subprocess.Popen:
        """Start ``argv`` on ``host`` (cwd: the repo), output to logs/NAME.log."""
        log = open(self.logs / f"{name}.log", "w")  # noqa: SIM115 (closed with the process)
        proc = subprocess.Popen(
            self.argv(host, argv),
            cwd=REPO,
            env=self.env(host, **env),
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
        )
        log.close()
        self._procs.append(proc)
        return proc

    def run(self, host: str, argv: list[str], timeout: float, **env: str):
        """Run ``argv`` on ``host`` to completion (captured output)."""
        return subprocess.run(
            self.argv(host, argv),
            cwd=REPO,
            env=self.env(host, **env),
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    def start_scheduler(self, log: str = "scheduler") -> subprocess.Popen:
        """README, multi-node step 2, on the scheduler host."""
        self.scheduler = self.start("sched", SCHEDULER_CMD, log)
        return self.scheduler

    def wait_gone(self, host: str, timeout: float = 30.0) -> None:
        """Wait until nothing runs in the host's namespace any more."""
        deadline = time.monotonic() + timeout
        while self.pids(host):
            if time.monotonic() > deadline:
                raise RuntimeError(f"processes still running on {host}: {self.pids(host)}")
            time.sleep(0.1)

    def start_workers(self, host: str, nworkers: str | None = None) -> subprocess.Popen:
        """README, multi-node step 3 on ``host`` (SCHEDULER: this cluster's scheduler);
        ``nworkers`` replaces the README's ``--nworkers`` value when given."""
        env = dict(a.split("=", 1) for a in WORKER_CMD if re.match(r"^[A-Z_]+=", a))
        argv = [a.replace("SCHEDULER", self.addr["sched"]) for a in WORKER_CMD[len(env) :]]
        if nworkers is not None:
            argv[argv.index("--nworkers") + 1] = nworkers
        return self.start(host, argv, f"workers-{host}", **env)

    def wait_workers(self, n: int, timeout: float = 60.0) -> list[str]:
        """Wait (from the scheduler host) until exactly ``n`` workers are connected; their
        addresses."""
        code = (
            "import sys, time\n"
            "from distributed import Client\n"
            f"c = Client({self.scheduler_address!r}, timeout={timeout})\n"
            f"deadline = time.monotonic() + {timeout}\n"
            f"while len(c.nthreads()) != {n} and time.monotonic() < deadline:\n"
            "    time.sleep(0.1)\n"
            "print(' '.join(sorted(c.nthreads())))\n"
            "c.close()\n"
        )
        res = self.run("sched", [sys.executable, "-c", code], timeout=timeout + 30)
        addrs = res.stdout.split()
        if res.returncode != 0 or len(addrs) != n:
            raise RuntimeError(f"expected {n} workers, got {addrs}: {res.stderr[-1500:]}")
        return addrs

    def pids(self, host: str) -> list[int]:
        """Processes running in the host's namespace."""
        res = _ip("netns", "pids", self.hosts[host], check=False)
        return [int(p) for p in res.stdout.split()]

    def kill(self, host: str, timeout: float = 10.0) -> None:
        """SIGKILL everything in the host's namespace until nothing is left."""
        deadline = time.monotonic() + timeout
        while (pids := self.pids(host)) and time.monotonic() < deadline:
            for pid in pids:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            time.sleep(0.05)
        for proc in self._procs:
            proc.poll()  # reap the ones that died

    def remove_node(self, host: str) -> None:
        """The node disappears with its network: link down, then every process killed."""
        self.link_down(host)
        self.kill(host)

    def stop_workers(self, host: str) -> None:
        """Stop the workers of a node (SIGTERM, then SIGKILL), keeping its network."""
        for pid in self.pids(host):
            try:
                os.kill(pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + 10
        while self.pids(host) and time.monotonic() < deadline:
            time.sleep(0.1)
        self.kill(host)

    # -- teardown -------------------------------------------------------------------------
    def leftovers(self) -> list[str]:
        """Namespaces or processes of this cluster that still exist."""
        names = _ip("netns", "list", check=False).stdout.split()
        out = [f"namespace {n}" for n in names if n.startswith(self.tag)]
        out += [f"process {pid}" for pid in processes_with(f"SHIMMY_NETNS_TAG={self.tag}")]
        out += [f"process {p.pid}" for p in self._procs if p.poll() is None]
        return out

    def close(self) -> list[str]:
        """Kill every process in the namespaces, delete the namespaces; what was left behind."""
        for host in self.hosts:
            if self.hosts[host] in self._made:
                self.kill(host)
        for proc in self._procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=10)
        for ns in reversed(self._made):
            _ip("netns", "del", ns, check=False)
        self._made.clear()
        return self.leftovers()

    def __enter__(self) -> NetnsCluster:
        try:
            return self.up()
        except BaseException:
            self.close()
            raise

    def __exit__(self, *exc) -> None:
        self.close()
