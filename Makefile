# Two commands on a fresh machine: `make demo` and `make test`.
# Both create the virtual environment when it is missing and install the project into it.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test install docs figures notebooks benchmarks clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP): $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e '.[test,progress,explore]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/ftcontrol demo --overwrite

test: $(STAMP)
	$(PY) -m pytest -q

# -E: rebuild every page, so -W sees the warnings of unchanged pages too.
docs: $(STAMP)
	$(PY) -m pip install --quiet -e '.[docs]'
	$(VENV)/bin/sphinx-build -W --keep-going -E -b html docs docs/_build/html

# The reproduction figures the docs show (docs/_static/reproduction) and their MANIFEST.json
# (code hash, PNG digests, data fingerprint; tests/test_doc_figures.py and `make docs` check it).
# Reruns `ftcontrol reproduce manipulator` and `montecarlo`: minutes, so not part of `make docs`.
figures: $(STAMP)
	$(PY) -m ftcontrol.reproduction.doc_numbers.figures

# JupyterLab on the tutorials, from this environment (Ctrl-C stops it). Jupyter refuses
# to run as root without --allow-root (containers, CI machines); nobody else gets it.
notebooks: $(STAMP)
	$(PY) -m pip install --quiet -e '.[notebooks]'
	cd docs/tutorials && $(abspath $(VENV))/bin/jupyter lab $(if $(filter 0,$(shell id -u)),--allow-root)

benchmarks: $(STAMP)
	$(PY) benchmarks/derive.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
