# `make test` builds .venv and both node_modules from nothing, installs everything and runs every
# test: pytest, then the Node.js client's `node --test` suite against a real server.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
NODE_STAMP := node_modules/.installed-stamp
NODE_CLIENT := clients/node
NODE_CLIENT_STAMP := $(NODE_CLIENT)/node_modules/.installed-stamp
EXTRAS := server,gymnasium,pettingzoo,trainer,dev
CHROMIUM := /usr/bin/chromium
APT_INSTALL := apt-get update && apt-get install -y --no-install-recommends chromium
SUDO_APT_INSTALL := sudo apt-get update && sudo apt-get install -y --no-install-recommends chromium
# pytest's workers (pytest-xdist): one per core and one more, since many tests wait on servers and
# trainers they start; `make test PYTEST_WORKERS=0` runs in one process.
# loadgroup: tests marked xdist_group share a worker (a costly fixture built once).
PYTEST_WORKERS ?= $(shell echo $$(( $$(nproc) + 1 )))
# `make train`'s run; e.g. `make train CONFIG=configs/basic_masked.yaml RUN=runs/basic_masked`.
CONFIG ?= configs/basic.yaml
RUN    ?= runs/basic

# `make test-images`: podman (with runc, and debootstrap for the local base image) and
# podman-compose, then tests/images (not part of `make test`: its builds take minutes).
PODMAN_PACKAGES := podman runc debootstrap
PODMAN_COMPOSE := podman-compose==1.6.0
IMAGE_TEST_TIMEOUT_S := 2400

.PHONY: install install-parts test test-images test-rllib lint proto proto-baseline bench train clean

# --no-compile: no byte-code for the thousands of installed modules (torch's alone took pip more
# CPU than the install itself); the ones a process imports are compiled then, once (`test` keeps
# byte-code caches on).
$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q --no-compile -c constraints.txt -e '.[$(EXTRAS)]'
	touch $(STAMP)

$(NODE_STAMP): package.json package-lock.json
	npm ci --no-audit --no-fund
	touch $(NODE_STAMP)

$(NODE_CLIENT_STAMP): $(NODE_CLIENT)/package.json $(NODE_CLIENT)/package-lock.json
	cd $(NODE_CLIENT) && npm ci --no-audit --no-fund
	touch $(NODE_CLIENT_STAMP)

# The viewer's browser test (tests/viewer) drives Debian's chromium, headless, through the
# root's playwright-core (installed by npm ci above). Installed as root or with passwordless
# sudo; otherwise this prints the command to run and the tests go on with that test skipped,
# saying why (with CI=true a chromium that cannot be installed is an error, here and there).
$(CHROMIUM):
	@if [ "$$(id -u)" = 0 ]; then set -x; $(APT_INSTALL); \
	elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then set -x; sudo sh -c '$(APT_INSTALL)'; \
	else \
	  echo "*** $(CHROMIUM) is missing, and make cannot install it (not root, no passwordless sudo)."; \
	  echo "*** Install it with:  $(SUDO_APT_INSTALL)"; \
	  if [ "$$CI" = true ]; then echo "*** CI=true: every test must run; stopping."; exit 1; fi; \
	  echo "*** Until then tests/viewer/test_browser.py is SKIPPED."; \
	fi

# The three installs at once (pip, and both npm ci, are independent), each one's output in one piece.
install:
	@$(MAKE) --no-print-directory -j3 --output-sync=target install-parts

install-parts: $(STAMP) $(NODE_STAMP) $(NODE_CLIENT_STAMP)
	@:

# The swarmnav.v1 protos `buf breaking` compares against, as a buf image committed beside them
# (so a shallow clone can check it): every later change to the contract must be additive. Made
# from the commit before the velocity action mode with `make proto-baseline`.
PROTO_BASELINE := 554641758e716681031ad5846495d1b21ad35dbe
PROTO_BASELINE_IMAGE := proto/baseline-v1.binpb

# ruff, the import layers (import-linter's contracts in pyproject.toml), the protos (style, and no
# breaking change since PROTO_BASELINE_IMAGE).
lint: install
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports
	node_modules/.bin/buf lint
	node_modules/.bin/buf breaking proto --against $(PROTO_BASELINE_IMAGE)

# Rebuilds PROTO_BASELINE_IMAGE from the commit PROTO_BASELINE (needs the git history).
proto-baseline: install
	node_modules/.bin/buf build '.git#ref=$(PROTO_BASELINE)' --path proto/swarmnav -o $(PROTO_BASELINE_IMAGE)

proto: install
	$(PY) scripts/generate_proto.py

# Byte-code caches on (__pycache__/), even where the environment turns them off
# (PYTHONDONTWRITEBYTECODE=1): else each of the many Python processes the tests start (servers,
# trainers, the documented commands) compiles the project's sources again.
WRITE_BYTECODE := PYTHONDONTWRITEBYTECODE=

test: lint $(CHROMIUM)
	$(WRITE_BYTECODE) $(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadgroup
	cd $(NODE_CLIENT) && $(WRITE_BYTECODE) SWARMNAV_SERVER=$(CURDIR)/$(VENV)/bin/swarmnav-server npm test

# Builds both images with podman and runs them: the server image driven from the host, then
# docker-compose.yml with podman-compose (tests/images/). Installs podman's packages as root;
# otherwise it prints the command, and the image tests are skipped, saying why (with CI=true
# that is an error, as for chromium above).
test-images: install
	@if command -v podman >/dev/null && command -v runc >/dev/null && command -v debootstrap >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ]; then set -x; apt-get update && apt-get install -y $(PODMAN_PACKAGES); \
	else \
	  echo "*** podman, runc or debootstrap is missing, and make cannot install them (not root)."; \
	  echo "*** Install them with:  sudo apt-get update && sudo apt-get install -y $(PODMAN_PACKAGES)"; \
	  if [ "$$CI" = true ]; then echo "*** CI=true: every test must run; stopping."; exit 1; fi; \
	  echo "*** Until then tests/images is SKIPPED."; \
	fi
	$(PY) -m pip install -q $(PODMAN_COMPOSE)
	$(PY) -m pytest -q --timeout $(IMAGE_TEST_TIMEOUT_S) tests/images

# RLlib on a two-node Ray cluster on this machine (tests/rllib/; docs/rllib.md): the tests build
# .venv-rllib from tests/rllib/requirements.txt (ray[rllib] pins its own gymnasium) and skip,
# saying why, when it cannot be built (with CI=true that is an error). Not part of `make test`
# (its run ends with a NOT RUN line for tests/rllib); .ci/run runs it after `make test`.
# pytest-timeout, per test and its fixtures: the first test builds the venv (up to 900 s).
RLLIB_TEST_TIMEOUT_S := 2400
test-rllib: install
	$(PY) -m pytest -q --timeout $(RLLIB_TEST_TIMEOUT_S) tests/rllib

# Ctrl-C stops the run after the update in progress, with a checkpoint, and exits 0 (a second one
# aborts at once); `make train RUN=DIR RESUME=1` continues it with its own config. On a terminal
# the trainer runs as a job of its own (`set -m`), so Ctrl-C reaches the trainer and not make,
# which would report an interrupt whatever the trainer did.
train: install
	@echo $(VENV)/bin/swarmnav-train $(if $(RESUME),--resume,--config $(CONFIG)) --run-dir $(RUN)
	@if [ -t 0 ]; then set -m; fi; SWARMNAV_RESUME_COMMAND='make train RUN=$(RUN) RESUME=1' \
	$(VENV)/bin/swarmnav-train $(if $(RESUME),--resume,--config $(CONFIG)) --run-dir $(RUN)

bench: install
	$(VENV)/bin/swarmnav-bench sim --scenario basic --agents 80 --worlds 1

clean:
	rm -rf $(VENV) node_modules $(NODE_CLIENT)/node_modules .pytest_cache
