# The two set-up commands of the README: `make demo` and `make test`. Both create .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT ?= demo-out

.PHONY: demo test test-fast lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(STAMP)

## Run the whole pipeline on the embedded default campaign and print the detection table.
demo: $(STAMP)
	$(BIN)/durumi-fdi demo --out $(DEMO_OUT)

## Run the test suite (in CI, i.e. CI=true, the slow tests too).
test: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/pytest $(if $(CI),,-m "not slow") -q

test-fast: $(STAMP)
	$(BIN)/pytest -m "not slow" -q -x

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) $(DEMO_OUT) .pytest_cache .ruff_cache
