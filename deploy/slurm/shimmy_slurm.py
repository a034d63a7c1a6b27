"""A shimmy map on a SLURM cluster with dask-jobqueue (HPC recipe; syntax- and render-checked by
tests/system/test_deploy.py, never submitted to a real SLURM here).

Run on a login node, from a checkout set up with ``./scripts/setup`` and ``.venv/bin/pip install
dask-jobqueue`` (the same checkout must be visible on the compute nodes, e.g. on a shared home)::

    .venv/bin/python deploy/slurm/shimmy_slurm.py --jobs 4 --cores 16 -- \
        --x caster_deg=0.5:4:0.25 --y mu=0.4:0.8:0.05 --speed 65 --out map.npz

The Dask scheduler runs in this process on the login node; each SLURM job is one node's worth of
single-threaded workers (one per core) that connect back to it. Kernels are compiled once per
node into node-local ``$TMPDIR`` (workers of the same node wait on the compile lock); every
worker runs this checkout's code, which the map checks before it starts. Everything after
``--`` is passed to ``shimmy map`` as it is.
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["REPO", "make_cluster", "main"]

REPO = Path(__file__).resolve().parents[2]


def make_cluster(
    cores: int = 16,
    memory: str = "32GB",
    walltime: str = "02:00:00",
    queue: str | None = None,
    account: str | None = None,
    interface: str | None = None,
    **kwargs,
):
    """A ``dask_jobqueue.SLURMCluster``: one job per node, ``cores`` single-threaded workers."""
    from dask_jobqueue import SLURMCluster

    return SLURMCluster(
        cores=cores,
        processes=cores,  # one worker process per core, one thread each (as in the README)
        memory=memory,
        walltime=walltime,
        queue=queue,
        account=account,
        interface=interface,  # e.g. "ib0" when the nodes reach the login node over InfiniBand
        python=str(REPO / ".venv" / "bin" / "python"),
        job_script_prologue=[
            "export SHIMMY_THREADS=1 OMP_NUM_THREADS=1",
            'export SHIMMY_CACHE_DIR="${TMPDIR:-/tmp}/shimmy-cache"',  # node-local disk
            f"cd {REPO}",
        ],
        **kwargs,
    )


def main(argv: list[str] | None = None) -> int:
    """Start the SLURM workers, run ``shimmy map`` on them, release them."""
    from distributed import Client

    from app.cli import main as shimmy

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=2, help="SLURM jobs (nodes)")
    ap.add_argument("--cores", type=int, default=16, help="cores per node")
    ap.add_argument("--memory", default="32GB", help="memory per node")
    ap.add_argument("--walltime", default="02:00:00")
    ap.add_argument("--queue", help="SLURM partition")
    ap.add_argument("--account", help="SLURM account")
    ap.add_argument("--interface", help="network interface of the nodes, e.g. ib0")
    ap.add_argument("map_args", nargs=argparse.REMAINDER, help="-- then shimmy map arguments")
    args = ap.parse_args(argv)
    map_args = [a for a in args.map_args if a != "--"]
    with make_cluster(
        args.cores, args.memory, args.walltime, args.queue, args.account, args.interface
    ) as cluster:
        cluster.scale(jobs=args.jobs)
        with Client(cluster) as client:
            client.wait_for_workers(args.jobs * args.cores, timeout=3600)
            return shimmy(["map", *map_args, "--scheduler", cluster.scheduler_address])


if __name__ == "__main__":
    raise SystemExit(main())
