# Quick start: `make dataset` renders a small default dataset, `make test` runs the tests.
# Both set up the environment first (system GL and FFmpeg libraries, .venv, package with CPU torch
# and the hf, export and ray extras).

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
# CPU build of torch: taken from a local wheel when pip has one (--no-index; its dependencies come
# with the package's below, from the usual index), else from PyTorch's CPU index.
TORCH_SPEC ?= torch>=2.2,<2.14
TORCH_INDEX ?= https://download.pytorch.org/whl/cpu
GL_PACKAGES := libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri libosmesa6
# FFmpeg's shared libraries, for torchcodec (the hf extra: loading a dataset with `datasets`).
FFMPEG_PACKAGES := ffmpeg
OUT ?= data
WORKERS ?= 0

.PHONY: setup system-deps dataset dataset-full test test-fast lint clean

system-deps:
	@missing=""; for p in $(GL_PACKAGES) $(FFMPEG_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing system libraries:$$missing"; \
	  if [ "$$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q --no-index --no-deps "$(TORCH_SPEC)" 2>/dev/null || $(PIP) install -q --index-url $(TORCH_INDEX) "$(TORCH_SPEC)"
	$(PIP) install -q -e ".[test,hf,export,ray]"
	touch $@

setup: system-deps $(VENV)/.installed

# A small default dataset: every message in every condition at reduced size (see README).
dataset: setup
	$(PY) generate.py --out $(OUT) --workers $(WORKERS) --size 160x128

# The full default dataset of the paper's protocol: 15 messages x 25 conditions at 320x256, 30 fps.
dataset-full: setup
	$(PY) generate.py --out $(OUT) --workers $(WORKERS)

test: setup
	$(PY) -m pytest -q

# The tests that neither render nor train (a minute or less): for the edit-test loop.
test-fast: setup
	$(PY) -m pytest -q -m "not slow"

lint: setup
	$(VENV)/bin/ruff check aqua_sim tests benchmarks tools generate.py
	$(VENV)/bin/ruff format --check aqua_sim tests benchmarks tools generate.py

clean:
	rm -rf $(VENV) .pytest_cache
