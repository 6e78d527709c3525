# evtms: two commands on a fresh machine (Python 3.11 or 3.12):
#   make reproduce   executes every numbered notebook into papermill_runs/ and figures/
#   make test        runs the test suite (including every notebook in quick mode)
PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3.12 2>/dev/null || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: install test test-fast reproduce reproduce-quick bench lab explore clean-venv

$(PY):
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] not in ((3, 11), (3, 12)))' 2>/dev/null || { echo "error: need Python 3.11 or 3.12 (found '$(PYTHON)'); run make PYTHON=/path/to/python3.11"; exit 2; }
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(PY) requirements.lock pyproject.toml
	@echo "[install 1/4] upgrading pip in $(VENV)"
	@$(PY) -m pip install --quiet --upgrade pip
	@echo "[install 2/4] installing the pinned packages of requirements.lock into $(VENV)"
	@echo "              (about 1.3 GB; typically 2 minutes without output, longer on a slow connection)"
	@$(PY) -m pip install --quiet -r requirements.lock
	@echo "[install 3/4] installing evtms in editable mode (the repository on the venv's path)"
	@$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	@echo "[install 4/4] registering the venv's Jupyter kernel 'python3' for the notebooks"
	@$(PY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (evtms)" >/dev/null
	@touch $(STAMP)
	@echo "[install] done: $(VENV)"

install: $(STAMP)

test: $(STAMP)
	@echo "[test] pytest, including every notebook in quick mode (3-4 minutes on two quiet cores with the compiled model cached; 19-35 minutes on a slower machine)"
	$(PY) -m pytest -q

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

reproduce: $(STAMP)
	@echo "[reproduce] every numbered notebook at the paper's budgets (1.5 minutes on two quiet cores; 25-35 minutes on a slower machine under load)"
	$(VENV)/bin/evtms reproduce

# small budgets, draft figures, two notebooks at once: 38 s on two quiet cores, 2.5-7.5 minutes on a slower machine
reproduce-quick: $(STAMP)
	$(VENV)/bin/evtms reproduce --quick --out /tmp/evtms-quick

# like-with-like speed figures (a few minutes on two cores); BENCH_ARGS=--json for machine-readable output
bench: $(STAMP)
	$(PY) benchmarks/bench_simulate.py $(BENCH_ARGS)

lab: $(STAMP)
	$(VENV)/bin/jupyter lab notebooks/

# the interactive explorer as an app: open the printed URL (http://localhost:8866) in a browser; Ctrl-C stops it
explore: $(STAMP)
	$(VENV)/bin/voila notebooks/explorer.ipynb --port 8866 --no-browser

clean-venv:
	rm -rf $(VENV)
