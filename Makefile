# The two set-up commands: `make run` renders an example scene, `make test` runs the tests.
# Each creates the virtual environment, installs the project and the Mesa EGL libraries first.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
EXAMPLE ?= combined
OUT ?= out

.PHONY: setup run test lint bench clean

$(BIN)/.installed: pyproject.toml
	scripts/system-deps.sh
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	touch $@

setup: $(BIN)/.installed

run: setup
	mkdir -p $(OUT)
	$(BIN)/texgen example $(EXAMPLE) > $(OUT)/$(EXAMPLE).json
	$(BIN)/texgen render $(OUT)/$(EXAMPLE).json -o $(OUT)/$(EXAMPLE)

test: setup
	$(BIN)/python -m pytest -q

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy renderer schemas

bench: setup
	$(BIN)/python bench/render.py

clean:
	rm -rf $(VENV) $(OUT) *.egg-info
