# sinkdem: `make demo` runs a small campaign and its report; `make test` runs the test suite.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: setup demo test lint decks docs clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test,parsl]'
	touch $@

demo: setup
	$(BIN)/sinkdem campaign examples/demo.toml -o runs/demo --jobs 2

test: setup lint
	$(BIN)/python -m pytest -q

# style: ruff's linter and formatter (configured in pyproject.toml, lines at most 100 characters)
lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

# re-render the committed decks of every preset (a test diffs them)
decks: setup
	$(BIN)/python -m orchestrator.checks.golden

# regenerate docs generated from the code
docs: setup
	$(BIN)/sinkdem templates doc docs/templates.md
	$(BIN)/python -m orchestrator.run.result docs/result.md

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache
