# tank_slosh_ros developer and user entry points.
#   make demo   - install into .venv and run the main job on the embedded default
#   make test   - install into .venv and run the test suite (without @slow cases)
#   make test-all, make bench, make lint, make figures
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install demo test test-all bench lint figures clean clean-cache

install: $(STAMP)

$(STAMP): setup.py setup.cfg requirements-ros.txt package.xml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade 'pip>=23.2' -q
	$(BIN)/python -m pip install -q -e '.[test]' -r requirements-ros.txt
	$(BIN)/tank-slosh compile
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/tank-slosh info config/paper_tank_ellipse_2400x1800.yaml
	$(BIN)/tank-slosh demo

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -m ''

bench: $(STAMP)
	$(BIN)/python -m benchmarks

lint: $(STAMP)
	$(BIN)/ruff check tank_slosh_ros test benchmarks

figures: $(STAMP)
	$(BIN)/tank-slosh figures --out figures_output

# numba's cache (__pycache__/*.nbi, *.nbc) is keyed on each kernel's own source file: the
# estimator's kernels do not notice a change of physics/_kernels.py that they call.
clean-cache:
	find tank_slosh_ros -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-cache
	rm -rf $(VENV) build install log demo_output figures_output *.egg-info
