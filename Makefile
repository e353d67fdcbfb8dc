# Two commands on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: demo test test-all bench accuracy reproduce figures docs clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@

demo: $(VENV)/.installed
	$(BIN)/swarmmap demo --out runs/demo --force

test: $(VENV)/.installed
	$(BIN)/python -m pytest -q -m "not slow"

test-all: $(VENV)/.installed
	$(BIN)/python -m pytest -q

# speed and memory, each figure beside its same-run reference, into docs/performance.md
bench: $(VENV)/.installed
	$(BIN)/python benchmarks/run_all.py

# the correctness studies at scale (thesis cases, random domains, chapter 7, fuzzing) into docs/accuracy.md
accuracy: $(VENV)/.installed
	$(BIN)/python studies/run_all.py

# the thesis's parameter studies, reduced (2 Dask workers), into runs/reproduce and docs/reproduction.md
reproduce: $(VENV)/.installed
	$(BIN)/python studies/reproduce.py

# the README's figures: the demo's, a field and a chapter-3 map, copied into docs/figures
figures: demo
	mkdir -p docs/figures
	cp runs/demo/figures/free_probability.png runs/demo/figures/barcode.png runs/demo/figures/agvd.png \
	   runs/demo/figures/metric_map.png runs/demo/figures/trajectories.png docs/figures/
	$(BIN)/swarmmap -q field field-gaussian-grid --out runs/field-grid --force
	cp runs/field-grid/figures/field.png docs/figures/field_grid.png
	$(BIN)/swarmmap -q pde adr-corner-square --out runs/adr-corner-square --force
	cp runs/adr-corner-square/figures/feature.png docs/figures/pde_corner_square.png

# the generated reference of every scenario key (tests/test_scenario.py fails when it is stale)
docs: $(VENV)/.installed
	$(BIN)/swarmmap scenario reference > docs/scenarios.md

clean:
	rm -rf $(VENV) runs build src/*.egg-info .pytest_cache
