# dcc_planner_ros: two commands. `make run` (the main job) and `make test`.
# Each creates or refreshes .venv from requirements.txt when it is missing or older than the pins.

PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   := .venv
STAMP  := $(VENV)/.installed
export OMP_NUM_THREADS := 1
RUN_OUT ?= runs/demo-$(shell date +%Y%m%d-%H%M%S)

.PHONY: run test venv clean

venv: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check --no-compile -r requirements.txt
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/dcc-planner demo --out $(RUN_OUT)

# two test processes, one per core (pytest-xdist; a test file stays in one process, so its
# module's fixtures are built once); then the tests marked alone, which assert a rate under load
test: $(STAMP)
	$(VENV)/bin/python -m pytest -q -n 2 --dist loadfile -m "not alone" --timeout=900 --durations=12 -p no:cacheprovider test
	$(VENV)/bin/python -m pytest -q -m alone --timeout=900 -p no:cacheprovider test

clean:
	rm -rf $(VENV) build install log
