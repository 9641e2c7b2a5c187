# Two commands set everything up on a fresh machine (python3 and the package registries):
#   make demo   - the main job on built-in defaults; prints where its outputs are
#   make test   - the whole test suite
#   make docs   - the documentation site (MkDocs, strict) into site/
# Each creates or updates .venv itself.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
OUT := out/demo

.PHONY: demo test bench docs venv clean

$(STAMP): pyproject.toml src/rocketfmu/core/_kernel.c $(wildcard src/rocketfmu/core/native/*.c src/rocketfmu/core/native/*.h)
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	@sh scripts/system-deps.sh
	$(PY) -m pip install -q -e ".[fmu,importers,viz,ray,weather,test,native,sensitivity,motors]"
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(PY) -m rocketfmu.demo --out $(OUT)

test: $(STAMP)
	$(PY) -m pytest -q

$(VENV)/.installed-bench: $(STAMP)
	$(PY) -m pip install -q -e ".[fmu,importers,viz,ray,weather,test,bench]"
	@touch $@

bench: $(VENV)/.installed-bench
	$(PY) bench/run.py

$(VENV)/.installed-docs: $(STAMP)
	$(PY) -m pip install -q -e ".[fmu,importers,viz,ray,weather,test,docs]"
	@touch $@

# --strict: a broken link, a missing picture or snippet, or an API reference that does not
# resolve fails the build.
docs: $(VENV)/.installed-docs
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict -d site

clean:
	rm -rf out build dist site *.egg-info
