# Two images from one file (the README's "Containers" section):
#   docker build --target server  -t swarmnav-server:0.1.0  .   the simulator over gRPC; no torch
#   docker build --target trainer -t swarmnav-trainer:0.1.0 .   adds PyTorch (CPU) and TensorBoard
# The pip commands are the README's "Install without make" commands, word for word
# (tests/deploy/test_images.py checks). `make test-images` builds both targets with podman
# and runs them (tests/images/), on a local Debian bookworm base given as PYTHON_IMAGE.
ARG PYTHON_IMAGE=python:3.11-slim-bookworm

FROM ${PYTHON_IMAGE} AS base
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/tmp/numba-cache
WORKDIR /opt/swarmnav
COPY pyproject.toml README.md constraints.txt ./
COPY clients/python clients/python
COPY server server
COPY trainer trainer
COPY scenarios scenarios
RUN python -m pip install --no-cache-dir -c constraints.txt '.[server]'
RUN useradd --create-home --uid 10001 swarmnav

FROM base AS server
USER swarmnav
# Compile the simulator's kernels into NUMBA_CACHE_DIR now, so that a container serves within
# a second or two instead of compiling for tens of seconds at every start.
RUN python -m swarmnav_server.sim.warmup
EXPOSE 50051
HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 \
    CMD ["swarmnav-health", "127.0.0.1:50051"]
CMD ["swarmnav-server", "--host", "0.0.0.0", "--port", "50051"]

FROM base AS trainer
RUN python -m pip install --no-cache-dir -c constraints.txt --extra-index-url https://download.pytorch.org/whl/cpu '.[trainer]'
COPY configs configs
RUN mkdir /runs && chown swarmnav /runs
USER swarmnav
VOLUME /runs
EXPOSE 6006
CMD ["swarmnav-train", "--env", "dns:///sim:50051", "--config", "configs/basic.yaml", "--run-dir", "/runs/basic", "--no-progress"]
