# Two commands do everything on a fresh machine:  `make demo`  and  `make test`.
# Both create .venv and install the project (pinned in pyproject.toml) when it is missing or out of date.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
DEMO_DIR ?= data/demo

.PHONY: install demo test bench lint clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# The main job on the built-in default data: a joint-labelled UR10 dataset and the synthetic human
# demonstrations with their ground truth (both resumable: a second run reuses what is already rendered).
demo: $(STAMP)
	$(PY) -m render robot --out $(DEMO_DIR)/robot --frames 1200 --size 128 --workers 2 --seed 0
	$(PY) -m render human-demos --out $(DEMO_DIR)/human --demos 20 --random-frames 500 --size 128 --workers 2 --seed 0

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) bench/render_speed.py --out bench/results/render_speed.json
	$(PY) bench/human_demo_speed.py --out bench/results/human_demo_speed.json
	$(PY) evaluate.py cycleae --out bench/results/cycleae --repeats 40

lint: $(STAMP)
	$(VENV)/bin/ruff check .

clean:
	rm -rf $(VENV) data/demo .pytest_cache
