# The two set-up commands: `make run` starts the service (http://127.0.0.1:8000, embedded
# workers, data under texgen-data/), `make test` runs the tests. Each creates the virtual
# environment and installs the project and the Mesa EGL libraries first.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
EXAMPLE ?= combined
OUT ?= out
HOST ?= 127.0.0.1
PORT ?= 8000
DATA ?= texgen-data

.PHONY: setup run example test lint bench clean

$(BIN)/.installed: pyproject.toml clients/python/pyproject.toml tools/gltf/package-lock.json
	scripts/system-deps.sh
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# the client library beside the project, from this checkout (never by name from a registry)
	$(BIN)/pip install -q -e '.[dev]' -e ./clients/python
	touch $@

setup: $(BIN)/.installed

run: setup
	$(BIN)/texgen serve --host $(HOST) --port $(PORT) --data-dir $(DATA)

example: setup
	mkdir -p $(OUT)
	$(BIN)/texgen example $(EXAMPLE) > $(OUT)/$(EXAMPLE).json
	$(BIN)/texgen render $(OUT)/$(EXAMPLE).json -o $(OUT)/$(EXAMPLE)

test: setup
	$(BIN)/python -m pytest -q

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy renderer schemas service testing
	cd clients/python && $(abspath $(BIN))/mypy

bench: setup
	$(BIN)/python bench/render.py
	$(BIN)/python bench/service.py
	$(BIN)/python bench/load.py
	$(BIN)/python bench/celery.py
	$(BIN)/python bench/accuracy.py
	$(BIN)/python bench/stability.py
	$(BIN)/python bench/glb.py
	$(BIN)/python bench/usd.py
	$(BIN)/python bench/readback.py
	$(BIN)/python bench/projectors.py

clean:
	rm -rf $(VENV) $(OUT) $(DATA) *.egg-info
