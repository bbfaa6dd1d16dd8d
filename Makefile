# Two commands for a fresh machine (see README.md):
#   make figures   regenerate every figure and table: execute every notebook in order, in place
#   make test      run every test: unit and property tests, then each notebook re-executed by nbval
# Both create or update the virtual environment .venv from environment.txt first.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: figures test lint bench dataset trials clean-venv

$(STAMP): environment.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

figures: $(STAMP)
	$(PY) -m grasplib notebooks

test: $(STAMP)
	$(PY) -m pytest --nbval --nbval-sanitize-with tests/nbval_sanitize.cfg -q

lint: $(STAMP)
	$(VENV)/bin/ruff check grasplib tests bench

bench: $(STAMP)
	for b in bench/bench_*.py; do $(PY) $$b || exit 1; done

dataset: $(STAMP)
	$(PY) -m grasplib dataset build

trials: $(STAMP)
	$(PY) -m grasplib experiments --jobs 2

clean-venv:
	rm -rf $(VENV)
