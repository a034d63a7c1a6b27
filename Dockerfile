# Image of the shimmy HTTP service on Debian bookworm with Debian's python3.
#
#   docker build -t shimmy .
#   docker run --rm -v shimmy-data:/data shimmy shimmy users add alice --admin   # prints a key
#   docker run -p 8000:8000 -v shimmy-data:/data shimmy
#   (podman: the same commands, `podman build --format docker -t shimmy .`)
#
# Tested in CI by scripts/container-test: it builds this file unchanged with buildah (on a
# debootstrap base tagged debian:bookworm-slim when no registry is reachable) and runs the server
# (the CMD's refusal without users, /healthz, 401 without a key, a real sweep with a key compared
# with the CLI, the non-root user, the HEALTHCHECK command).
# Docker keeps the HEALTHCHECK; buildah and podman keep it only with `--format docker`.
#
# gcc and libc6-dev are part of the image: the simulator compiles generated C (with OpenMP) at
# first use. Kernels are compiled at run time, not at build time: the flags include
# -march=native, so a kernel built on the build host could use instructions the serving host
# lacks. They are cached per container in SHIMMY_CACHE_DIR.
FROM debian:bookworm-slim

# pip's index and TLS trust at build time, for networks where only a mirror or a TLS-intercepting
# proxy is reachable (scripts/container-test passes the host's own; PIP_CERT names a CA bundle
# mounted into the build). Left unset, pip uses its default index and its own CA bundle.
ARG PIP_INDEX_URL
ARG PIP_EXTRA_INDEX_URL
ARG PIP_CERT
ARG PIP_DEFAULT_TIMEOUT

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    VIRTUAL_ENV=/opt/venv \
    PATH=/opt/venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    SHIMMY_DATA_DIR=/data \
    SHIMMY_CACHE_DIR=/home/shimmy/.cache/shimmy

RUN apt-get update \
    && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
        python3 python3-venv gcc libc6-dev \
    && apt-get clean && rm -rf /var/lib/apt/lists/* \
    && groupadd --gid 10001 shimmy \
    && useradd --uid 10001 --gid 10001 --create-home --shell /usr/sbin/nologin shimmy \
    && mkdir -p /data "$SHIMMY_CACHE_DIR" \
    && chown -R 10001:10001 /data /home/shimmy \
    && python3 -m venv "$VIRTUAL_ENV"

# Dependencies first (from pyproject.toml alone), so that a change of the source rebuilds only
# the layers below; setuptools and wheel (the build backend) too, so that installing the package
# needs no network.
WORKDIR /opt/shimmy
COPY pyproject.toml ./
RUN python -c 'import tomllib; p = tomllib.load(open("pyproject.toml", "rb")); \
print("\n".join(p["build-system"]["requires"] + p["project"]["dependencies"] \
+ p["project"]["optional-dependencies"]["postgres"] + p["project"]["optional-dependencies"]["dask"]))' \
    > /tmp/requirements.txt \
    && pip install -r /tmp/requirements.txt \
    && rm /tmp/requirements.txt

# Only what the package needs (.dockerignore keeps out .venv, tests, data/ and caches).
COPY README.md ./
COPY dynamics ./dynamics
COPY optimizer ./optimizer
COPY app ./app
RUN pip install --no-build-isolation ".[postgres,dask]" \
    && rm -rf build ./*.egg-info

USER 10001:10001
WORKDIR /home/shimmy
VOLUME ["/data"]
EXPOSE 8000
# SHIMMY_HEALTHCHECK_URL only matters when the server listens elsewhere than port 8000.
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s \
    CMD python -c "import os, sys, urllib.request as u; sys.exit(u.urlopen(os.environ.get('SHIMMY_HEALTHCHECK_URL', 'http://127.0.0.1:8000/healthz'), timeout=4).status != 200)"
# DATABASE_URL=postgresql+psycopg://user:pass@host/db switches the job store to PostgreSQL;
# SHIMMY_WORKERS sets the number of job worker processes.
# Access: the image is safe by default. Bound to 0.0.0.0, the server needs users in its job store
# (`shimmy users add NAME [--admin]` in a container on the same /data volume or DATABASE_URL;
# requests then need `Authorization: Bearer KEY`); without any it refuses to start and says so.
# To run it open on a trusted network instead: `-e SHIMMY_ALLOW_UNAUTHENTICATED=1` (or append
# --allow-unauthenticated to the command).
CMD ["shimmy", "serve", "--host", "0.0.0.0", "--port", "8000"]
