# Image of the shimmy HTTP service: `docker build -t shimmy . && docker run -p 8000:8000 -v
# shimmy-data:/data shimmy`. UNTESTED: no Docker engine runs on the development machines; the
# steps mirror scripts/setup and `shimmy serve`, which are tested.
#
# python:3.11 (the full Debian image, not -slim) because the simulator compiles generated C with
# gcc at first use. Kernels are compiled at run time, not at build time: the flags include
# -march=native, so a kernel built on the build host could use instructions the serving host
# lacks. They are cached per container in SHIMMY_CACHE_DIR.
FROM python:3.11

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    SHIMMY_DATA_DIR=/data \
    SHIMMY_CACHE_DIR=/home/shimmy/.cache/shimmy

RUN gcc --version >/dev/null \
    && useradd --create-home --uid 10001 --shell /usr/sbin/nologin shimmy \
    && mkdir -p /data /home/shimmy/.cache/shimmy \
    && chown -R shimmy:shimmy /data /home/shimmy/.cache

WORKDIR /opt/shimmy
# Only what the package needs (not .venv, data/ or caches of the work tree).
COPY pyproject.toml README.md ./
COPY dynamics ./dynamics
COPY optimizer ./optimizer
COPY app ./app
RUN pip install ".[postgres]"

USER shimmy
VOLUME ["/data"]
EXPOSE 8000
# DATABASE_URL=postgresql://user:pass@host/db switches the job store to PostgreSQL;
# SHIMMY_WORKERS sets the number of job worker processes.
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s \
    CMD python -c "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status != 200)"
CMD ["shimmy", "serve", "--host", "0.0.0.0", "--port", "8000"]
