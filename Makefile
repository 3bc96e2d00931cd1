# DOC swarm — the two set-up commands of the README:
#   make demo   create the venv, build the workspace, run the quickstart scenario headless
#   make test   the same set-up, then the test suite
# Everything is idempotent: a second call only rebuilds what changed.
PYTHON ?= python3
VENV   := .venv
STAMP  := $(VENV)/.requirements-installed
BUILT  := install/.colcon-built
SOURCES := $(shell find src scenarios -type f \( -name '*.py' -o -name '*.xml' -o -name '*.cfg' -o -name '*.yaml' -o -name 'doc-swarm' \) 2>/dev/null)
DEMO_OUT ?= runs/demo
PYTEST_ARGS ?=

.PHONY: all demo test build venv clean bench
all: build

$(STAMP): requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -r requirements.txt
	touch $@

venv: $(STAMP)

$(BUILT): $(STAMP) $(SOURCES)
	./tools/with-env --no-install colcon build --base-paths src --event-handlers console_cohesion- summary-
	touch $@

build: $(BUILT)

demo: build
	./tools/with-env doc-swarm run quickstart --out $(DEMO_OUT)

test: build
	./tools/with-env python -m pytest $(PYTEST_ARGS)

bench: build
	./tools/with-env sh -c 'for b in bench/bench_*.py; do echo "== $$b"; python $$b || exit 1; done'

clean:
	rm -rf build install log $(VENV) runs
