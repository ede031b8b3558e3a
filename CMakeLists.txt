cmake_minimum_required(VERSION 3.15)
project(flexjoint C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# One version for the Python package and the C library: the one line of src/flexjoint/_version.py.
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/src/flexjoint/_version.py" FJ_VERSION_LINE REGEX "^__version__ = \"[^\"]+\"")
string(REGEX REPLACE "^__version__ = \"([^\"]+)\".*" "\\1" FJ_VERSION "${FJ_VERSION_LINE}")
if(NOT FJ_VERSION)
  message(FATAL_ERROR "no __version__ = \"...\" line in src/flexjoint/_version.py")
endif()

find_library(MATH_LIBRARY m)
# No -ffast-math: the engine relies on NaN/Inf propagating to detect divergence.
set(FJ_COPTS -O3 -fno-math-errno -Wall -Wextra)

# The layers, lowest first, one target per folder. A target sees only the include directories of the targets it
# links, so a layer that includes a header of a layer above it (or of one it may not use) does not compile.
#   ctrl/   controller library (freestanding)           may use: nothing
#   dyn/    rigid-body dynamics                          may use: nothing (ctrl/ types only, none needed yet)
#   plant/  elastic joints, PMSM, inverters              may use: dyn, ctrl
#   sense/  sensor models                                may use: plant, ctrl
#   engine/ validation, references, drives, records, integrator, stepping, ABI; include/ its public header
file(GLOB FJ_CTRL_SOURCES CONFIGURE_DEPENDS csrc/ctrl/*.c)
add_library(fj_ctrl OBJECT ${FJ_CTRL_SOURCES})
target_include_directories(fj_ctrl PUBLIC csrc/ctrl)
target_compile_options(fj_ctrl PRIVATE ${FJ_COPTS})

# The single-precision build of the same controller sources (-DFJC_SINGLE_PRECISION, link names fjcf_*, see
# csrc/ctrl/fjc_f32_names.h): the code an MCU with a single-precision FPU runs, linked into the simulator as the
# drive kinds pd_f32, dsmc_f32, sme_f32 (docs/embedded.md). Listed, not globbed: a source joins once it is
# float-clean and renamed. Built with the warnings that catch implicit double arithmetic, as errors.
set(FJ_CTRL_F32_SOURCES csrc/ctrl/fjc_switching.c csrc/ctrl/fjc_pd.c csrc/ctrl/fjc_dsmc.c csrc/ctrl/fjc_sme.c
  csrc/ctrl/fjc_diff.c)
set(FJ_F32_WARN -Wdouble-promotion -Wfloat-conversion -Werror)
add_library(fj_ctrl_f32 OBJECT ${FJ_CTRL_F32_SOURCES})
target_include_directories(fj_ctrl_f32 PUBLIC csrc/ctrl)
target_compile_definitions(fj_ctrl_f32 PUBLIC FJC_SINGLE_PRECISION)
target_compile_options(fj_ctrl_f32 PRIVATE ${FJ_COPTS} ${FJ_F32_WARN})

add_library(fj_dyn OBJECT csrc/dyn/fj_dyn.c csrc/dyn/fj_planar2.c csrc/dyn/fj_serial.c)
target_include_directories(fj_dyn PUBLIC csrc/dyn)
target_compile_options(fj_dyn PRIVATE ${FJ_COPTS})

add_library(fj_plant OBJECT csrc/plant/fj_plant.c)
target_include_directories(fj_plant PUBLIC csrc/plant)
target_link_libraries(fj_plant PUBLIC fj_dyn fj_ctrl)
target_compile_options(fj_plant PRIVATE ${FJ_COPTS})

add_library(fj_sense OBJECT csrc/sense/fj_sensor.c)
target_include_directories(fj_sense PUBLIC csrc/sense)
target_link_libraries(fj_sense PUBLIC fj_plant fj_ctrl)
target_compile_options(fj_sense PRIVATE ${FJ_COPTS})

add_library(fj_engine OBJECT csrc/engine/fj_validate.c csrc/engine/fj_ref.c csrc/engine/fj_drives.c
  csrc/engine/fj_step.c csrc/engine/fj_abi.c)
target_include_directories(fj_engine PUBLIC csrc/include PRIVATE csrc/engine)
target_link_libraries(fj_engine PUBLIC fj_sense fj_plant fj_dyn fj_ctrl)
target_compile_options(fj_engine PRIVATE ${FJ_COPTS})
target_compile_definitions(fj_engine PRIVATE FJ_VERSION_STRING="${FJ_VERSION}")

# the engine's single-precision bridge (csrc/engine/fj_drives_f32.c): sees only the float controller headers
add_library(fj_engine_f32 OBJECT csrc/engine/fj_drives_f32.c)
target_include_directories(fj_engine_f32 PRIVATE csrc/engine)
target_link_libraries(fj_engine_f32 PUBLIC fj_ctrl_f32)
target_compile_options(fj_engine_f32 PRIVATE ${FJ_COPTS} ${FJ_F32_WARN})

add_library(flexjoint SHARED $<TARGET_OBJECTS:fj_ctrl> $<TARGET_OBJECTS:fj_dyn> $<TARGET_OBJECTS:fj_plant>
  $<TARGET_OBJECTS:fj_sense> $<TARGET_OBJECTS:fj_engine> $<TARGET_OBJECTS:fj_ctrl_f32>
  $<TARGET_OBJECTS:fj_engine_f32>)
target_link_libraries(flexjoint PUBLIC fj_engine)
# calls between the library's own functions bind inside it (no PLT indirection for the drive table's calls into
# the controllers)
target_link_options(flexjoint PRIVATE -Wl,-Bsymbolic)
if(MATH_LIBRARY)
  target_link_libraries(flexjoint PRIVATE ${MATH_LIBRARY})
endif()

# The public headers, in the order the Python loader reads them (fj.h includes the others).
set(FJ_PUBLIC_HEADERS csrc/ctrl/fjc.h csrc/ctrl/fjc_switching.h csrc/ctrl/fjc_pd.h csrc/ctrl/fjc_dsmc.h
  csrc/ctrl/fjc_sme.h csrc/ctrl/fjc_diff.h csrc/ctrl/fjc_pwm.h csrc/ctrl/fjc_foc.h csrc/dyn/fj_dyn.h csrc/plant/fj_plant.h
  csrc/sense/fj_sense.h csrc/plant/fj_inverter.h
  csrc/include/fj.h)

option(FJ_BUILD_TESTS "Build the standalone C tests" OFF)
option(FJ_BUILD_BENCH "Build the C benchmark" OFF)

# Installed in the Python package's layout (the library and the headers the loader reads): by pip through
# scikit-build-core, and by `make dev` into src/ (cmake --install build/dev --prefix src).
install(TARGETS flexjoint LIBRARY DESTINATION flexjoint RUNTIME DESTINATION flexjoint)
install(FILES ${FJ_PUBLIC_HEADERS} DESTINATION flexjoint/include)

if(FJ_BUILD_TESTS)
  enable_testing()
  add_executable(test_core tests/c/test_core.c)
  target_include_directories(test_core PRIVATE tests/c)
  target_link_libraries(test_core PRIVATE flexjoint ${MATH_LIBRARY})
  add_test(NAME core COMMAND test_core)
endif()

if(FJ_BUILD_BENCH)
  # Standalone engine benchmark (bench/fj_bench.c), linked to the same shared core Python loads.
  add_executable(fj_bench bench/fj_bench.c)
  target_include_directories(fj_bench PRIVATE tests/c)
  target_compile_options(fj_bench PRIVATE -O2 -Wall -Wextra)
  target_link_libraries(fj_bench PRIVATE flexjoint ${MATH_LIBRARY})
endif()
