# Two commands set everything up on a fresh machine: `make check` and `make test`.
PY      ?= python3.11
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.PHONY: venv check test bench plot clean

venv: $(STAMP)

$(STAMP): requirements.txt pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip==25.3 setuptools==80.9.0
	$(BIN)/python -m pip install -q -r requirements.txt
	$(BIN)/python -m pip install -q --no-deps --no-build-isolation -e .
	touch $(STAMP)

# The main job.
check: $(STAMP)
	$(BIN)/dltlab tables

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/core_throughput.py

plot: $(STAMP)
	$(BIN)/python scripts/pp_offset_monte_carlo.py --out pp_offset.png

clean:
	rm -rf $(VENV) build dist *.egg-info
