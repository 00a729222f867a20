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

# The physics and estimator tests once more on numba's pure-Python path (the kernels' source
# run as Python) and on OpenBLAS's generic and Haswell kernels: results that hold on other
# CPUs, not only on the code paths this host picks.  ~35 min on 2 cores.
JIT_FREE := test/test_estimator.py test/test_estimator_parts.py test/test_rigid_body.py \
	test/test_sections.py test/test_slosh.py test/test_roll_plane.py test/test_rollover.py \
	test/test_simulate.py test/test_estimator_closed_loop.py test/test_estimator_glitches.py \
	test/test_estimator_lever_arm.py test/test_estimator_liquid.py \
	test/test_estimator_prediction.py test/test_estimator_scenarios.py test/test_modes.py \
	test/test_estimator_block.py

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -m ''
	NUMBA_DISABLE_JIT=1 $(BIN)/python -m pytest -q $(JIT_FREE)
	OPENBLAS_CORETYPE=Prescott $(BIN)/python -m pytest -q
	OPENBLAS_CORETYPE=Haswell $(BIN)/python -m pytest -q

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
	$(BIN)/python -c 'import shutil, tank_slosh_ros.model_cache as m; d = m.cache_dir(); d and shutil.rmtree(d, ignore_errors=True)' 2>/dev/null || true

clean: clean-cache
	rm -rf $(VENV) build install log demo_output figures_output *.egg-info
