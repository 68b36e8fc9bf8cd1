# The README's two commands: `make run` (the main job) and `make test` (the whole suite).
# Both start from nothing but python3: the virtual environment is created when missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= out
# the test processes of `make test` and `make quick` (pytest-xdist; each file runs in one)
TEST_WORKERS ?= 2

.PHONY: run test quick lint bench docs clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[test]'
	touch $@

run: $(VENV)/.installed
	$(BIN)/neurorat run plus-maze --physics brax --seed 1060 --out $(OUT)/plus-maze
	@echo "make run: the plus-maze replication is in $(OUT)/plus-maze (recording.nc, metrics.json, place_map.png, trajectory_*.png, selection.png)"

test: $(VENV)/.installed
	$(BIN)/ruff check .
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

quick: $(VENV)/.installed
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile -m 'not slow' -x -q

lint: $(VENV)/.installed
	$(BIN)/ruff check . && $(BIN)/ruff format --check neurorat tests benchmarks examples

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/bench_basal_ganglia.py
	$(BIN)/python benchmarks/bench_environment.py

docs: $(VENV)/.installed
	$(BIN)/neurorat describe --circuit rat --out docs/images/rat_brain.png > /dev/null
	$(BIN)/neurorat describe --circuit rat --lesion amygdala --lesion ventral.stn=0.5 \
		--out docs/images/rat_brain_lesioned.png > /dev/null
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict -d site
	@echo "make docs: site written to site/ (open site/index.html)"

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
