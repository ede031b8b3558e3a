# flexjoint: every target creates the local virtual environment if it is missing and installs the package
# (with its C core, compiled by pip through scikit-build-core + CMake) before doing its job.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= results
JOBS ?= 2

.PHONY: run test install install-run bench ctest clean dev

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip

# What the main job needs: the package and its run-time dependencies only.
install-run: $(PY)
	$(PY) -m pip install .

# Everything: the package with the test tools (Pinocchio, import-linter), the sweep tools (Dask, Parquet) and the URDF tools (yourdfpy, example-robot-data).
install: $(PY)
	$(PY) -m pip install ".[test,sweep,robots]"

# The main job: reproduce the seed paper's study (figures, metrics table, report) into $(OUT)/.
run: install-run
	$(VENV)/bin/flexjoint reproduce --out $(OUT) --jobs $(JOBS)

# The full test suite: the C core's own tests (CMake + ctest), the import contracts, then pytest.
test: install ctest
	$(VENV)/bin/lint-imports
	$(PY) -m pytest -q

ctest:
	cmake -S . -B build/ctest -DFJ_BUILD_TESTS=ON -DCMAKE_BUILD_TYPE=Release > /dev/null
	cmake --build build/ctest -j $(JOBS) > /dev/null
	ctest --test-dir build/ctest --output-on-failure

bench: install
	cmake -S . -B build/bench -DFJ_BUILD_BENCH=ON -DCMAKE_BUILD_TYPE=Release > /dev/null
	cmake --build build/bench -j $(JOBS) > /dev/null
	build/bench/fj_bench
	$(PY) bench/bench_engine.py
	$(PY) bench/bench_serial.py

clean:
	rm -rf build $(VENV) $(OUT)

# Developer loop: build the core into build/dev and drop it next to the sources, so that
# `PYTHONPATH=src .venv/bin/python -m pytest` uses the working tree without reinstalling.
dev: $(PY)
	cmake -S . -B build/dev -DCMAKE_BUILD_TYPE=Release > /dev/null
	cmake --build build/dev -j $(JOBS) > /dev/null
	rm -rf src/flexjoint/include
	cmake --install build/dev --prefix src > /dev/null
