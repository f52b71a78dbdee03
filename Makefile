# Everything from a fresh clone: `make test` (ruff, then pytest), `make run`. The venv lives in .venv/
# (with a COLCON_IGNORE so colcon never crawls it) and is (re)installed only when
# requirements.txt, setup.py or setup.cfg change.

SHELL   := /bin/bash
PYTHON  ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed

# ROS 2 isolation: discovery on loopback only, and a random domain unless the caller
# chose one (Fast DDS/Linux: 0-101 is the safe range).  It is the run's starting point: each
# pytest-xdist worker takes its own share of 1..101, one free id per ROS test
# (test/helpers/dds.py), so concurrent workers and concurrent runs never share a domain.
ifeq ($(origin ROS_DOMAIN_ID),undefined)
ROS_DOMAIN_ID := $(shell $(PYTHON) -c 'import random; print(random.randint(1, 101))')
endif
ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE
export PIP_DISABLE_PIP_VERSION_CHECK := 1

.PHONY: all venv test lint run run-tractor run-season run-field bench soak clean

all: test

venv: $(STAMP)

$(VPY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): requirements.txt setup.py setup.cfg | $(VPY)
	touch $(VENV)/COLCON_IGNORE
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q -r requirements.txt
	$(VPY) -m pip install -q -e .
	touch $@

# The suite in TEST_JOBS pytest-xdist workers (auto: one per core; 0: one process, no xdist),
# the tests shared out one by one, those of an xdist_group together (--dist loadgroup).
# pytest's exit status is make's: "no tests ran" (5) fails the target, and says so.
TEST_JOBS ?= auto
TEST_ARGS ?=
test: $(STAMP)
	$(VENV)/bin/ruff check .
	@echo "ROS_DOMAIN_ID=$(ROS_DOMAIN_ID) ROS_AUTOMATIC_DISCOVERY_RANGE=$(ROS_AUTOMATIC_DISCOVERY_RANGE)"
	@rc=0; set -x; $(VPY) -m pytest -q -n $(TEST_JOBS) --dist loadgroup $(TEST_ARGS) test || rc=$$?; \
	{ set +x; } 2>/dev/null; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest ran no tests (exit 5)" >&2; fi; exit $$rc

lint: $(STAMP)
	$(VENV)/bin/ruff check .

run: $(STAMP)
	$(VENV)/bin/tire-traction demo

# the synthetic MFWD tractor (bags/mfwd_tractor) into the node in tractor mode
run-tractor: $(STAMP)
	$(VENV)/bin/tire-traction demo --bag mfwd

# a synthetic season (2 tractors x 2 fields x 2 days, docs/season.md) scored on the local pool
run-season: $(STAMP)
	mkdir -p out
	test -d out/season_bags || $(VENV)/bin/tire-traction make-bag --kind season out/season_bags
	$(VENV)/bin/tire-traction season out/season_bags --tractor-params mfwd=config/mfwd_tractor.yaml --out out/season

# the synthetic two-zone field (bags/field_zones, GNSS) -> its map: out/field_zones_map/
# map.geojson, map.png, map.mcap (docs/field.md)
run-field: $(STAMP)
	$(VENV)/bin/tire-traction map bags/field_zones --params config/field_zones.yaml \
		--out out/field_zones_map --force

bench: $(STAMP)
	$(VPY) bench/run_bench.py

soak: $(STAMP)
	$(VPY) bench/soak.py

# Mutation testing, not in CI (an hour or more on 2 cores; docs/testing.md): cosmic-ray over
# the modules of mutation/*.toml, each mutated in its own copy of the tree (the work tree is
# never touched).  Results: build/mutation/$(MUTATION_LABEL)/summary.md.
#   make mutation MUTATION_MODULES="slip core" MUTATION_ARGS="--rerun-survivors-of before"
.PHONY: mutation
MUTATION_LABEL   ?= latest
MUTATION_MODULES ?=
MUTATION_ARGS    ?=
mutation: $(STAMP)
	$(VPY) mutation/run.py --label $(MUTATION_LABEL) $(MUTATION_ARGS) $(MUTATION_MODULES)

clean:
	rm -rf $(VENV) build install log .pytest_cache .hypothesis *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
