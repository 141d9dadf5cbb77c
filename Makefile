# The two set-up commands of the README: `make demo` and `make test`. Both create .venv on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT ?= demo-out

.PHONY: demo test test-fast lint bench clean reference heldout ood alfa-reference alfa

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

## The shipped default reference library of the simulated DURUMI-II (training seeds 101, 102). Without the
## response monitor: it must not judge a designed excitation, and a window is known only at its end, so on
## flights with a test card its decisions would not be causal (docs/results.md, section 1c).
REF_WORK ?= out/reference-build
reference: $(STAMP)
	$(BIN)/durumi-fdi simulate --campaign table1 -n 8 --seed 101 --out $(REF_WORK)/sim --workers 2
	$(BIN)/durumi-fdi simulate --campaign table1 -n 40 --seed 102 --conditions normal --out $(REF_WORK)/sim_n --workers 2
	$(BIN)/durumi-fdi batch $(REF_WORK)/sim $(REF_WORK)/sim_n -o $(REF_WORK)/est --aircraft durumi2 \
		--stages segment,estimate --workers 2
	$(BIN)/durumi-fdi reference build $(REF_WORK)/est --aircraft durumi2 --without-monitor response \
		--out pipeline/reference/durumi2_reference.json

## Held-out evaluation (seeds never used for the reference): 20 flights per condition + 100 normal flights, with
## all evidence (docs/heldout) and without the recorded surface outputs (docs/heldout-no-surface-outputs).
HELDOUT ?= out/heldout
heldout: $(STAMP)
	$(BIN)/durumi-fdi simulate --campaign table1 -n 20 --seed 201 --out $(HELDOUT)/sim --workers 2
	$(BIN)/durumi-fdi simulate --campaign table1 -n 100 --seed 202 --conditions normal --out $(HELDOUT)/sim_n --workers 2
	$(BIN)/durumi-fdi batch $(HELDOUT)/sim $(HELDOUT)/sim_n -o $(HELDOUT)/results --aircraft durumi2 \
		--reference pipeline/reference/durumi2_reference.json --workers 2
	$(BIN)/durumi-fdi evaluate $(HELDOUT)/results --report docs/heldout --json > $(HELDOUT)/evaluation.json
	$(BIN)/durumi-fdi batch $(HELDOUT)/sim $(HELDOUT)/sim_n -o $(HELDOUT)/no-surface-outputs --aircraft durumi2 \
		--reference pipeline/reference/durumi2_reference.json --no-surface-outputs --workers 2
	$(BIN)/durumi-fdi evaluate $(HELDOUT)/no-surface-outputs --report docs/heldout-no-surface-outputs --json \
		> $(HELDOUT)/no-surface-outputs.json

## The shipped reference of the ALFA Carbon Z T-28 (normal parts of the ALFA flights; every flight it holds is
## judged without itself): monitors' training data, trims and estimates of all sequences in ALFA_DATA.
ALFA_DATA ?= ../shared/data/alfa/processed
ALFA_WORK ?= out/alfa
alfa-reference: $(STAMP)
	$(BIN)/durumi-fdi batch $(ALFA_DATA) -o $(ALFA_WORK)/est --aircraft carbon_z_t28 --stages segment,estimate \
		--workers 2
	$(BIN)/durumi-fdi reference build $(ALFA_WORK)/est --aircraft carbon_z_t28 \
		--out pipeline/reference/carbon_z_t28_reference.json

## The ALFA evaluation of docs/alfa-results.md: the main commands on every sequence, with all evidence and
## without the recorded surface outputs.
alfa: $(STAMP)
	$(BIN)/durumi-fdi batch $(ALFA_DATA) -o $(ALFA_WORK)/full --aircraft carbon_z_t28 --workers 2
	$(BIN)/durumi-fdi evaluate $(ALFA_WORK)/full --report docs/alfa/full --json > $(ALFA_WORK)/full.json
	$(BIN)/durumi-fdi batch $(ALFA_DATA) -o $(ALFA_WORK)/no-surface-outputs --aircraft carbon_z_t28 \
		--no-surface-outputs --workers 2
	$(BIN)/durumi-fdi evaluate $(ALFA_WORK)/no-surface-outputs --report docs/alfa/no-surface-outputs --json \
		> $(ALFA_WORK)/no-surface-outputs.json

## Out-of-distribution evaluation (pipeline/campaigns/ood.toml: stuck angles, loss, turbulence, airspeeds and onsets
## no reference is built from; seed $(OOD_SEED), 5 flights per fault condition, 10 per healthy one) against the shipped
## reference; the moderate-turbulence flights alone in $(OOD)/evaluation_moderate.json.
OOD ?= out/ood
# 701 reports. 301 was the development seed (looked at while the decision was being built); 401 reported until
# the response monitor joined the simulated reference, when its moderate-turbulence false alarms (5 of 40) led
# to the rough-air rule of fdi/response/gust.py; 501 reported until its two false engine alarms in moderate air
# (isolation 96.9 %) led to the thrust monitor's rough-air rule (fdi/thrust_air.py, developed on 301); 601 was
# run with that rule's first version (limit fitted on scaled drops: a false engine alarm), which was then
# changed: since then 401, 501 and 601 have been looked at too, and are not the report.
OOD_SEED ?= 701
ood: $(STAMP)
	$(BIN)/durumi-fdi simulate --campaign ood -n 5 --seed $(OOD_SEED) --out $(OOD)/sim --workers 2
	$(BIN)/durumi-fdi batch $(OOD)/sim -o $(OOD)/results --aircraft durumi2 \
		--reference pipeline/reference/durumi2_reference.json --workers 2
	$(BIN)/durumi-fdi evaluate $(OOD)/results --report docs/ood --json > $(OOD)/evaluation.json
	$(BIN)/durumi-fdi evaluate $(OOD)/results/*_moderate_*.mcap --json > $(OOD)/evaluation_moderate.json
