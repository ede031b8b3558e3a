# flexjoint: every target creates the local virtual environment if it is missing and installs the package
# (with its C core, compiled by pip through scikit-build-core + CMake) before doing its job, but only when one of
# the package's inputs changed since the last install (a stamp file in the environment records it).
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= results
JOBS ?= 2

.PHONY: run test install install-run bench ctest clean dev embedded embedded-deps bench-deps pin-bench

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip

# What an install is made from: when none of these changed since the stamp was written, `pip install` is skipped
# (it took 24 s with nothing to do). The core that `make dev` copies into src/flexjoint (include/, csrc/, the
# library) is not an input.
PKG_INPUTS := pyproject.toml CMakeLists.txt README.md $(shell find csrc src/flexjoint -type f \( -name '*.py' -o \
  -name '*.c' -o -name '*.h' -o -name '*.txt' -o -name '*.cmake' \) -not -path 'src/flexjoint/include/*' \
  -not -path 'src/flexjoint/csrc/*' -not -path '*/__pycache__/*' 2> /dev/null)
RUN_STAMP := $(VENV)/.flexjoint-installed-run
ALL_STAMP := $(VENV)/.flexjoint-installed-all

# What the main job needs: the package and its run-time dependencies only.
install-run: $(RUN_STAMP)
$(RUN_STAMP): $(PKG_INPUTS) | $(PY)
	$(PY) -m pip install .
	@touch $@

# Everything: the package with the test tools (Pinocchio, import-linter, hypothesis, fmpy), the sweep tools (Dask,
# Parquet), the URDF tools (yourdfpy, example-robot-data) and the FMU tools (fmpy). It is also what install-run
# installs.
install: $(ALL_STAMP)
$(ALL_STAMP): $(PKG_INPUTS) | $(PY)
	$(PY) -m pip install ".[test,sweep,robots,fmi]"
	@touch $@ $(RUN_STAMP)

# The main job: reproduce the seed paper's study (figures, metrics table, report) into $(OUT)/.
run: install-run
	$(VENV)/bin/flexjoint reproduce --out $(OUT) --jobs $(JOBS)

# The full test suite: the C core's own tests (CMake + ctest), the import contracts, then pytest (which includes a
# short, deterministic run of the fuzz harnesses in tests/fuzz/); -rs lists every skipped test with its reason.
test: install ctest
	$(VENV)/bin/lint-imports
	$(PY) -m pytest -q -rs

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
	build/bench/fj_bench_batch 500000 3
	$(PY) bench/bench_batch.py
	$(PY) bench/bench_engine.py
	$(PY) bench/bench_startup.py
	$(PY) bench/bench_serial.py
	$(MAKE) -s pin-bench

# Forward dynamics per call against Pinocchio's aba in C++ (bench/pin_aba.cpp, docs/serial.md §7): Pinocchio's and
# Boost's headers from the pin wheel (cmeel.prefix in the venv's site-packages), Eigen's from Debian's libeigen3-dev
# (installed where missing, with g++). The models come from bench/export_arm.py (the wheel has no urdfdom headers).
BENCH_PKGS := g++ libeigen3-dev
bench-deps:
	@missing=""; for p in $(BENCH_PKGS); do dpkg -s $$p > /dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  sudo=""; [ "$$(id -u)" = 0 ] || sudo=sudo; \
	  echo "installing$$missing"; \
	  $$sudo apt-get update && DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y --no-install-recommends $$missing; \
	fi

# evaluated when a recipe runs (after install): the pin wheel's prefix
CMEEL = $(shell $(PY) -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")/cmeel.prefix
# every flag is explained in bench/pin_aba.cpp's header comment
PIN_CXXFLAGS = -std=c++17 -O3 -fno-math-errno -DNDEBUG -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -isystem $(CMEEL)/include \
  -isystem /usr/include/eigen3 -Icsrc/dyn
build/pinbench/pin_aba: bench/pin_aba.cpp csrc/dyn/fj_dyn.h
	@mkdir -p build/pinbench
	@echo "compiling bench/pin_aba.cpp (Pinocchio header-only, about 1.5 min)"
	g++ $(PIN_CXXFLAGS) -Wall -Wextra $< -o $@ -Lbuild/bench -lflexjoint -Wl,-rpath,$(CURDIR)/build/bench

pin-bench: install bench-deps
	cmake -S . -B build/bench -DFJ_BUILD_BENCH=ON -DCMAKE_BUILD_TYPE=Release > /dev/null
	cmake --build build/bench -j $(JOBS) > /dev/null
	$(MAKE) -s build/pinbench/pin_aba
	@for r in panda ur5; do $(PY) bench/export_arm.py $$r build/pinbench/$$r.txt && build/pinbench/pin_aba build/pinbench/$$r.txt || exit 1; done

clean:
	rm -rf build $(VENV) $(OUT)

# Developer loop: build the core into build/dev and drop it next to the sources, so that
# `PYTHONPATH=src .venv/bin/python -m pytest` uses the working tree without reinstalling; regenerate the field
# reference of docs/scenario.md from the config models (a new drive class appears there).
dev: $(PY)
	cmake -S . -B build/dev -DCMAKE_BUILD_TYPE=Release > /dev/null
	cmake --build build/dev -j $(JOBS) > /dev/null
	rm -rf src/flexjoint/include src/flexjoint/csrc
	cmake --install build/dev --prefix src > /dev/null
	PYTHONPATH=src $(PY) -m flexjoint.config.docgen
