"""Deployment recipes: the Kubernetes manifest validates against the Kubernetes schema and its
parts refer to each other consistently; the SLURM (dask-jobqueue) example compiles and renders a
job script with the README's worker settings. Neither is run against a real cluster here."""

from __future__ import annotations

import py_compile
import shlex
import sys
from pathlib import Path

import kubernetes_validate as kv
import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
MANIFEST = REPO / "deploy" / "kubernetes" / "shimmy.yaml"
SLURM = REPO / "deploy" / "slurm" / "shimmy_slurm.py"
K8S_VERSION = "1.30"


@pytest.fixture(scope="module")
def docs() -> list[dict]:
    return [d for d in yaml.safe_load_all(MANIFEST.read_text()) if d]


def _by_kind(docs, kind):
    return {d["metadata"]["name"]: d for d in docs if d["kind"] == kind}


def _containers(dep):
    return dep["spec"]["template"]["spec"]["containers"]


def test_manifest_matches_the_kubernetes_schema(docs):
    assert {d["kind"] for d in docs} == {"Deployment", "Service", "PersistentVolumeClaim"}
    for d in docs:
        kv.validate(d, K8S_VERSION, strict=True)  # raises on unknown or ill-typed fields


def test_selectors_ports_and_volumes_fit_together(docs):
    deps, svcs = _by_kind(docs, "Deployment"), _by_kind(docs, "Service")
    pvcs = _by_kind(docs, "PersistentVolumeClaim")
    for name, dep in deps.items():
        spec = dep["spec"]
        assert (
            spec["selector"]["matchLabels"].items()
            <= spec["template"]["metadata"]["labels"].items()
        ), name
        vols = {v["name"]: v for v in spec["template"]["spec"].get("volumes", [])}
        for c in _containers(dep):
            for m in c.get("volumeMounts", []):
                assert m["name"] in vols, (name, m)
        for v in vols.values():
            if "persistentVolumeClaim" in v:
                assert v["persistentVolumeClaim"]["claimName"] in pvcs
    for name, svc in svcs.items():
        sel = svc["spec"]["selector"].items()
        targets = [
            d for d in deps.values() if sel <= d["spec"]["template"]["metadata"]["labels"].items()
        ]
        assert len(targets) == 1, name
        ports = {p["name"]: p["containerPort"] for c in _containers(targets[0]) for p in c["ports"]}
        for p in svc["spec"]["ports"]:
            assert p["targetPort"] in ports or p["targetPort"] in ports.values(), (name, p)


def test_workers_and_service_reach_the_scheduler_as_the_readme_says(docs):
    deps, svcs = _by_kind(docs, "Deployment"), _by_kind(docs, "Service")
    sched = svcs["shimmy-dask-scheduler"]
    address = f"tcp://{sched['metadata']['name']}:{sched['spec']['ports'][0]['port']}"
    worker = _containers(deps["shimmy-dask-worker"])[0]
    cmd = worker["command"]
    assert cmd[:3] == ["dask", "worker", address]
    assert cmd[cmd.index("--nthreads") + 1] == "1"
    env = {e["name"]: e.get("value") for e in worker["env"]}
    assert env["SHIMMY_THREADS"] == "1" and env["SHIMMY_CACHE_DIR"]
    assert worker["resources"]["limits"]["cpu"] == "1"  # one single-threaded worker per core
    service = _containers(deps["shimmy-service"])[0]
    assert {e["name"]: e.get("value") for e in service["env"]}["DASK_SCHEDULER_ADDRESS"] == address
    assert service["command"][:2] == ["shimmy", "serve"]
    images = {c["image"] for d in deps.values() for c in _containers(d)}
    assert len(images) == 1  # one revision everywhere: the map refuses mismatched workers
    readme = (REPO / "README.md").read_text()
    assert "dask worker tcp://SCHEDULER:8786 --nworkers auto --nthreads 1" in readme


def test_slurm_example_compiles_and_renders_a_job_script(tmp_path):
    py_compile.compile(str(SLURM), cfile=str(tmp_path / "x.pyc"), doraise=True)
    sys.path.insert(0, str(SLURM.parent))
    try:
        import shimmy_slurm
    finally:
        sys.path.remove(str(SLURM.parent))
    # scheduler on loopback, nothing submitted: only the job script is rendered
    with shimmy_slurm.make_cluster(
        cores=8, memory="16GB", queue="compute", scheduler_options={"host": "127.0.0.1"}
    ) as cluster:
        script = cluster.job_script()
    lines = script.splitlines()
    assert "#SBATCH --cpus-per-task=8" in lines and "#SBATCH -p compute" in lines
    assert "export SHIMMY_THREADS=1 OMP_NUM_THREADS=1" in lines
    assert any(line.startswith("export SHIMMY_CACHE_DIR=") and "TMPDIR" in line for line in lines)
    worker = shlex.split(lines[-1])
    assert worker[0] == str(REPO / ".venv" / "bin" / "python")
    assert "distributed.cli.dask_worker" in worker and worker[worker.index("--nworkers") + 1] == "8"
    assert worker[worker.index("--nthreads") + 1] == "1"
