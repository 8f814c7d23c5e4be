# The two commands a new user needs: `make serve` and `make test`.
# Both create the virtual environment in .venv and install the project first.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
HOST ?= 127.0.0.1
PORT ?= 8000
REGION ?= andorra

.PHONY: install serve test lint bench clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

install: $(VENV)/.installed

serve: install
	$(VENV)/bin/ecoroute serve --host $(HOST) --port $(PORT) --region $(REGION)

test: install
	bash scripts/ensure-chromium.sh
	sh scripts/ensure-nginx.sh
	$(PY) -m pytest -q

lint: install
	$(VENV)/bin/ruff check app tests benchmarks docs
	$(VENV)/bin/ruff format --check app tests benchmarks docs

bench: install
	$(PY) -m benchmarks

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
