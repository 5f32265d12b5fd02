# Two commands set a fresh machine up: `make demo` and `make test` (see README.md).
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
TORCH   := torch==2.13.0

.PHONY: demo test test-slow lint bench clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# torch first: with torch==2.13.0 already installed, the project's looser `torch>=` range
# installs nothing more, instead of pulling a multi-GB CUDA build.
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet $(TORCH)
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

# The main job: plan the example mission (comparison table, missions, map, log), then fly
# it on the built-in simulator at 40x with the mission's wind (coverage, MCAP log path).
demo: $(STAMP)
	$(BIN)/uavcover plan missions/example.yaml
	$(BIN)/uavcover fly missions/example.yaml --sim --speedup 40

test: $(STAMP)
	$(BIN)/ruff check uavcover sim tests
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

bench: $(STAMP)
	$(BIN)/uavcover bench env

clean:
	rm -rf $(VENV) build *.egg-info
