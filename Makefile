# The two set-up commands the README promises: `make demo` and `make test`.
# Each creates .venv if missing, installs the CPU torch wheel first (so nothing pulls a CUDA
# build), then the package with every extra, then runs.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test install clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e ".[all,dev]"
	touch $(STAMP)

install: $(STAMP)

# A few minutes of real PPO training (TorchRL) with CURATE on MultiRoom, on CPU, then its plots.
# The simulated-student teacher comparison is still there: $(BIN)/curate-demo
demo: $(STAMP)
	$(BIN)/python -m agents_torchrl.demo

test: $(STAMP)
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) demo_output .pytest_cache
