# The two set-up commands the README promises: `make demo` and `make test`.
# Each creates .venv if missing, installs the CPU torch wheel first (so nothing pulls a CUDA
# build), then the package with every extra, then runs.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test docs install clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e ".[all,dev,docs]"
	touch $(STAMP)

install: $(STAMP)

# A few minutes of real PPO training (TorchRL) with CURATE on MultiRoom, on CPU, then its plots.
# The simulated-student teacher comparison is still there: $(BIN)/curate-demo
demo: $(STAMP)
	$(BIN)/python -m agents_torchrl.demo

# ruff (configured in pyproject.toml) first: lint and format are checked, not rewritten.
test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q

# The documentation site, in strict mode (a warning fails the build): build/site/index.html.
# Redraws the level pictures whose task-space declaration changed and runs the teachers'
# simulated-student comparison (cached under build/docs-cache). -E reads every page again:
# Sphinx repeats no warning of a page it does not reread, so a second strict build would pass.
docs: $(STAMP)
	CURRICULUM_DOCS_PICTURES=draw CURRICULUM_DOCS_RESULTS=compute \
		$(BIN)/python -m sphinx -b html -c docs -E -W --keep-going -n -q . build/site
	@echo "site: build/site/index.html"

clean:
	rm -rf $(VENV) demo_output .pytest_cache
