# flexjoint: every target creates the local virtual environment if it is missing and installs the package
# (with its C core, compiled by pip through scikit-build-core + CMake) before doing its job.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= results
JOBS ?= 2

.PHONY: run test install install-run bench ctest clean dev embedded embedded-deps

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

# The controllers on emulated MCUs (docs/embedded.md): installs the cross toolchain and QEMU where missing (Debian
# packages), cross-compiles csrc/ctrl for Cortex-M4F (float) and Cortex-M7 (double, float), replays the golden
# vectors of tests/vectors on QEMU's MPS2 boards, writes build/embedded/report.md and runs the host comparison.
EMBEDDED_PKGS := gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm
embedded-deps:
	@missing=""; for p in $(EMBEDDED_PKGS); do dpkg -s $$p > /dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  sudo=""; [ "$$(id -u)" = 0 ] || sudo=sudo; \
	  echo "installing$$missing"; \
	  $$sudo apt-get update && DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y --no-install-recommends $$missing; \
	fi

embedded: install embedded-deps
	$(MAKE) -s -C embedded
	$(PY) embedded/check.py --qemu --out build/embedded/report.md
	FJ_EMBEDDED=1 $(PY) -m pytest -q tests/test_embedded.py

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
