# The README's two commands: `make run` (the main job) and `make test` (the whole suite).
# Both start from nothing but python3: the virtual environment is created when missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= out

.PHONY: run test quick lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[test]'
	touch $@

run: $(VENV)/.installed
	$(BIN)/neurorat selection --out $(OUT)/selection
	@echo "make run: outputs written to $(OUT)/selection (selection.nc, selection.png)"

test: $(VENV)/.installed
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

quick: $(VENV)/.installed
	$(BIN)/python -m pytest -m 'not slow' -x -q

lint: $(VENV)/.installed
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/bench_basal_ganglia.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
