# The simulator, a trainer collecting from it, and TensorBoard (README: "Containers").
#   docker compose up --build                  one sim (viewer on :8080), the trainer, TensorBoard on :6006
#   docker compose up --build --scale sim=4    four sims; the trainer collects from all
#                                              four (dns:///sim resolves to each replica)
# ${VAR:-default}: every default is what a container needs; the variables exist so the
# same lines can run elsewhere (tests/deploy/test_compose.py runs each command on the
# host, on loopback) and so a run can be pointed at another config:
#   TRAIN_CONFIG=configs/smoke.yaml docker compose up --build
name: swarmnav

services:
  sim:
    build:
      context: .
      target: server
    image: swarmnav-server:0.1.0
    command: ["swarmnav-server", "--host", "${SIM_BIND:-0.0.0.0}", "--port", "${SIM_PORT:-50051}",
              "--viewer-port", "${VIEWER_PORT:-8080}"]
    ports:
      # One host port per replica: 50051 alone, 50051-50054 with --scale sim=4;
      # the browser viewer likewise on 8080 (8080-8083).
      - "${SIM_PUBLISH:-50051-50054}:${SIM_PORT:-50051}"
      - "${VIEWER_PUBLISH:-8080-8083}:${VIEWER_PORT:-8080}"
    healthcheck:
      test: ["CMD", "swarmnav-health", "127.0.0.1:${SIM_PORT:-50051}"]
      interval: 10s
      timeout: 5s
      start_period: 30s
      retries: 3
    stop_signal: SIGTERM
    stop_grace_period: 15s

  trainer:
    build:
      context: .
      target: trainer
    image: swarmnav-trainer:0.1.0
    depends_on:
      sim:
        condition: service_healthy
    command:
      - swarmnav-train
      - --env
      - dns:///${SIM_HOST:-sim}:${SIM_PORT:-50051}
      - --config
      - ${TRAIN_CONFIG:-configs/basic.yaml}
      - --run-dir
      - ${RUNS_DIR:-/runs}/${RUN_NAME:-basic}
      - --no-progress
    volumes:
      - runs:/runs
    stop_signal: SIGTERM
    stop_grace_period: 60s  # the update in progress ends with a checkpoint
    restart: "no"

  tensorboard:
    build:
      context: .
      target: trainer
    image: swarmnav-trainer:0.1.0
    command: ["tensorboard", "--logdir", "${RUNS_DIR:-/runs}", "--host", "${TB_BIND:-0.0.0.0}", "--port", "${TB_PORT:-6006}"]
    ports:
      - "${TB_PORT:-6006}:${TB_PORT:-6006}"
    volumes:
      - runs:/runs:ro

volumes:
  runs: {}
