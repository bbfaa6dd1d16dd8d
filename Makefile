# Two commands for a fresh machine (see README.md):
#   make figures   regenerate every figure and table: execute every notebook in order, in place
#   make test      run every test: unit and property tests, then each notebook re-executed by nbval
#                  (what a test run writes goes to a temporary folder: the working tree is left as it was)
#   make lab       JupyterLab on notebooks/ with the project's environment, on 127.0.0.1 (open the URL it prints)
# Each creates or updates the virtual environment .venv from environment.txt first.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: figures test lab lint bench dataset trials clean-venv

$(STAMP): environment.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

LAB_PORT ?= 8888
# Jupyter refuses to run as root unless told; root is what containers and CI machines run as
LAB_ROOT := $(if $(filter 0,$(shell id -u)),--allow-root)

# figures/ is written here and nowhere else, whatever GRASPLIB_FIGURES a shell left set
figures: $(STAMP)
	env -u GRASPLIB_FIGURES $(PY) -m grasplib notebooks

# conftest.py points GRASPLIB_FIGURES at a temporary folder for the run (the nbval kernels inherit it)
test: $(STAMP)
	$(PY) -m pytest --nbval --nbval-sanitize-with tests/nbval_sanitize.cfg -q

lab: $(STAMP)
	$(VENV)/bin/jupyter lab --ServerApp.root_dir=notebooks --ServerApp.ip=127.0.0.1 --ServerApp.port=$(LAB_PORT) \
		--no-browser $(LAB_ROOT)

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
