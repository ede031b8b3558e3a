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
# No -ffast-math: the engine relies on NaN/Inf propagating to detect divergence. No fused multiply-add either
# (-ffp-contract=off): the batched lanes give each lane the scalar engine's bits, operation by operation.
set(FJ_COPTS -O3 -fno-math-errno -ffp-contract=off -Wall -Wextra)

# The layers, lowest first, one target per folder. A target sees only the include directories of the targets it
# links, so a layer that includes a header of a layer above it (or of one it may not use) does not compile.
#   base/   status codes, the error report, math helpers    may use: libc, <math.h>
#   ctrl/   controller library (freestanding)           may use: nothing
#   dyn/    rigid-body dynamics                          may use: base
#   plant/  elastic joints, PMSM, inverters              may use: base, dyn, ctrl
#   sense/  sensor models                                may use: base, plant, ctrl
#   task/   robot-level outer loops (docs/task.md)       may use: base, dyn
#   engine/ validation, references, drives (engine/drives/: one adapter file per kind), records, integrator,
#           stepping, ABI; include/ its public header
file(GLOB FJ_BASE_SOURCES CONFIGURE_DEPENDS csrc/base/*.c)
add_library(fj_base OBJECT ${FJ_BASE_SOURCES})
target_include_directories(fj_base PUBLIC csrc/base)
target_compile_options(fj_base PRIVATE ${FJ_COPTS})

file(GLOB FJ_CTRL_SOURCES CONFIGURE_DEPENDS csrc/ctrl/*.c)
add_library(fj_ctrl OBJECT ${FJ_CTRL_SOURCES})
target_include_directories(fj_ctrl PUBLIC csrc/ctrl)
target_compile_options(fj_ctrl PRIVATE ${FJ_COPTS})

# The single-precision build of the same controller sources (-DFJC_SINGLE_PRECISION, link names fjcf_*, see
# csrc/ctrl/fjc_f32_names_impl.h): the code an MCU with a single-precision FPU runs, linked into the simulator as the
# drive kinds pd_f32, dsmc_f32, sme_f32 (docs/embedded.md). Listed, not globbed: a source joins once its functions
# have float link names in fjc_f32_names_impl.h. Built with the warnings that catch implicit double arithmetic, as
# errors.
set(FJ_CTRL_F32_SOURCES csrc/ctrl/fjc_switching.c csrc/ctrl/fjc_pd.c csrc/ctrl/fjc_dsmc.c csrc/ctrl/fjc_sme.c
  csrc/ctrl/fjc_diff.c)
set(FJ_F32_WARN -Wdouble-promotion -Wfloat-conversion -Werror)
add_library(fj_ctrl_f32 OBJECT ${FJ_CTRL_F32_SOURCES})
target_include_directories(fj_ctrl_f32 PUBLIC csrc/ctrl)
target_compile_definitions(fj_ctrl_f32 PUBLIC FJC_SINGLE_PRECISION)
target_compile_options(fj_ctrl_f32 PRIVATE ${FJ_COPTS} ${FJ_F32_WARN})

file(GLOB FJ_DYN_SOURCES CONFIGURE_DEPENDS csrc/dyn/*.c)
add_library(fj_dyn OBJECT ${FJ_DYN_SOURCES})
target_include_directories(fj_dyn PUBLIC csrc/dyn)
target_link_libraries(fj_dyn PUBLIC fj_base)
target_compile_options(fj_dyn PRIVATE ${FJ_COPTS})

file(GLOB FJ_PLANT_SOURCES CONFIGURE_DEPENDS csrc/plant/*.c)
add_library(fj_plant OBJECT ${FJ_PLANT_SOURCES})
target_include_directories(fj_plant PUBLIC csrc/plant)
target_link_libraries(fj_plant PUBLIC fj_base fj_dyn fj_ctrl)
target_compile_options(fj_plant PRIVATE ${FJ_COPTS})

file(GLOB FJ_SENSE_SOURCES CONFIGURE_DEPENDS csrc/sense/*.c)
add_library(fj_sense OBJECT ${FJ_SENSE_SOURCES})
target_include_directories(fj_sense PUBLIC csrc/sense)
target_link_libraries(fj_sense PUBLIC fj_base fj_plant fj_ctrl)
target_compile_options(fj_sense PRIVATE ${FJ_COPTS})

file(GLOB FJ_TASK_SOURCES CONFIGURE_DEPENDS csrc/task/*.c)
add_library(fj_task OBJECT ${FJ_TASK_SOURCES})
target_include_directories(fj_task PUBLIC csrc/task)
target_link_libraries(fj_task PUBLIC fj_base fj_dyn)
target_compile_options(fj_task PRIVATE ${FJ_COPTS})

# The drive table: every `FJ_DRIVE(name)` and `FJ_DRIVE_F32(name, ...)` line of csrc/engine/drives/*.c is a kind
# (docs/developing.md, "Adding a drive"), collected here into a generated fj_drive_table.c, in file-name order. A
# change of any adapter re-runs this step.
file(GLOB FJ_DRIVE_SOURCES CONFIGURE_DEPENDS csrc/engine/drives/*.c)
list(SORT FJ_DRIVE_SOURCES)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${FJ_DRIVE_SOURCES})
set(FJ_DRIVE_KINDS "")
foreach(src ${FJ_DRIVE_SOURCES})
  file(STRINGS ${src} lines REGEX "^FJ_DRIVE(_F32)?\\(")
  foreach(line ${lines})
    if(line MATCHES "^FJ_DRIVE\\(([A-Za-z0-9_]+)\\)")
      list(APPEND FJ_DRIVE_KINDS ${CMAKE_MATCH_1})
    elseif(line MATCHES "^FJ_DRIVE_F32\\(([A-Za-z0-9_]+),")
      list(APPEND FJ_DRIVE_KINDS ${CMAKE_MATCH_1}_f32)
    endif()
  endforeach()
endforeach()
set(FJ_DRIVE_TABLE_C "/* Generated by CMake from the FJ_DRIVE lines of csrc/engine/drives/: do not edit. */\n")
string(APPEND FJ_DRIVE_TABLE_C "#include \"fj_engine_impl.h\"\n")
set(FJ_DRIVE_TABLE_ENTRIES "")
foreach(k ${FJ_DRIVE_KINDS})
  string(APPEND FJ_DRIVE_TABLE_C "extern const fj_drive_def fj_drive_${k};\n")
  string(APPEND FJ_DRIVE_TABLE_ENTRIES "    &fj_drive_${k},\n")
endforeach()
string(APPEND FJ_DRIVE_TABLE_C "const fj_drive_def *const fj_drive_table[] = {\n${FJ_DRIVE_TABLE_ENTRIES}};\n")
string(APPEND FJ_DRIVE_TABLE_C "const int fj_drive_table_size = (int)(sizeof fj_drive_table / sizeof fj_drive_table[0]);\n")
set(FJ_GENERATED ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(WRITE ${FJ_GENERATED}/fj_drive_table.c.new "${FJ_DRIVE_TABLE_C}")
configure_file(${FJ_GENERATED}/fj_drive_table.c.new ${FJ_GENERATED}/fj_drive_table.c COPYONLY)

file(GLOB FJ_ENGINE_SOURCES CONFIGURE_DEPENDS csrc/engine/*.c)
# the batched lanes' entry points are their own object library (below): the FMU's sources leave the lanes out
list(FILTER FJ_ENGINE_SOURCES EXCLUDE REGEX "/fj_batch\\.c$")
add_library(fj_engine OBJECT ${FJ_ENGINE_SOURCES} ${FJ_DRIVE_SOURCES} ${FJ_GENERATED}/fj_drive_table.c)
target_include_directories(fj_engine PUBLIC csrc/include csrc/engine/drives PRIVATE csrc/engine)
target_link_libraries(fj_engine PUBLIC fj_base fj_sense fj_plant fj_dyn fj_ctrl fj_task)
target_compile_options(fj_engine PRIVATE ${FJ_COPTS})
target_compile_definitions(fj_engine PRIVATE FJ_VERSION_STRING="${FJ_VERSION}")

# The batched lanes (docs/batch.md): the lane kernel (csrc/engine/lanes/) and the lane pass of every adapter with an
# `FJ_DRIVE_LANES(name)` line, compiled once per instruction set with its lanes per vector (FJ_LANES); fj_batch.c
# picks one at run time from the CPU's features. The lane table of each set is generated from those lines.
set(FJ_DRIVE_LANE_SOURCES "")
set(FJ_DRIVE_LANE_KINDS "")
foreach(src ${FJ_DRIVE_SOURCES})
  file(STRINGS ${src} lines REGEX "^FJ_DRIVE_LANES\\(")
  foreach(line ${lines})
    if(line MATCHES "^FJ_DRIVE_LANES\\(([A-Za-z0-9_]+)\\)")
      list(APPEND FJ_DRIVE_LANE_KINDS ${CMAKE_MATCH_1})
      list(APPEND FJ_DRIVE_LANE_SOURCES ${src})
    endif()
  endforeach()
endforeach()
list(REMOVE_DUPLICATES FJ_DRIVE_LANE_SOURCES)
set(FJ_LANES_TABLE_C "/* Generated by CMake from the FJ_DRIVE_LANES lines of csrc/engine/drives/: do not edit. */\n")
string(APPEND FJ_LANES_TABLE_C "#include \"fj_lanes_model_impl.h\"\n")
set(FJ_LANES_TABLE_ENTRIES "")
foreach(k ${FJ_DRIVE_LANE_KINDS})
  string(APPEND FJ_LANES_TABLE_C "extern const fj_drive_lanes_def FJ_LSYM(fj_drive_lanes_${k});\n")
  string(APPEND FJ_LANES_TABLE_ENTRIES "    &FJ_LSYM(fj_drive_lanes_${k}),\n")
endforeach()
string(APPEND FJ_LANES_TABLE_C
  "const fj_drive_lanes_def *const FJ_LSYM(fj_drive_lanes_table)[] = {\n${FJ_LANES_TABLE_ENTRIES}    0};\n")
file(WRITE ${FJ_GENERATED}/fj_drive_lanes_table.c.new "${FJ_LANES_TABLE_C}")
configure_file(${FJ_GENERATED}/fj_drive_lanes_table.c.new ${FJ_GENERATED}/fj_drive_lanes_table.c COPYONLY)
file(GLOB FJ_LANE_SOURCES CONFIGURE_DEPENDS csrc/engine/lanes/*.c)
set(FJ_LANE_ISAS portable)
set(FJ_LANES_portable 2)
set(FJ_LANE_FLAGS_portable "")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  list(APPEND FJ_LANE_ISAS avx2 avx512)
  set(FJ_LANES_avx2 4)
  set(FJ_LANE_FLAGS_avx2 -mavx2)
  set(FJ_LANES_avx512 8)
  set(FJ_LANE_FLAGS_avx512 -mavx512f -mavx512dq -mavx512bw -mavx512vl)
endif()
add_library(fj_batch OBJECT csrc/engine/fj_batch.c)
target_include_directories(fj_batch PRIVATE csrc/engine)
target_link_libraries(fj_batch PUBLIC fj_engine)
target_compile_options(fj_batch PRIVATE ${FJ_COPTS})
set(FJ_LANE_OBJECTS $<TARGET_OBJECTS:fj_batch>)
foreach(isa ${FJ_LANE_ISAS})
  string(TOUPPER ${isa} ISA)
  add_library(fj_lanes_${isa} OBJECT ${FJ_LANE_SOURCES} ${FJ_DRIVE_LANE_SOURCES} ${FJ_GENERATED}/fj_drive_lanes_table.c)
  target_include_directories(fj_lanes_${isa} PRIVATE csrc/include csrc/engine csrc/engine/drives csrc/engine/lanes)
  target_link_libraries(fj_lanes_${isa} PUBLIC fj_base fj_sense fj_plant fj_dyn fj_ctrl fj_task)
  target_compile_definitions(fj_lanes_${isa} PRIVATE FJ_LANES=${FJ_LANES_${isa}} FJ_LANE_ISA=${isa})
  target_compile_options(fj_lanes_${isa} PRIVATE ${FJ_COPTS} ${FJ_LANE_FLAGS_${isa}})
  target_compile_definitions(fj_batch PRIVATE FJ_LANES_${ISA}=${FJ_LANES_${isa}})
  list(APPEND FJ_LANE_OBJECTS $<TARGET_OBJECTS:fj_lanes_${isa}>)
endforeach()

# The float pass of the same adapters (their FJ_DRIVE_F32_BRIDGE parts): sees the float controller headers and the
# base layer's constants only, never fj.h.
add_library(fj_engine_f32 OBJECT ${FJ_DRIVE_SOURCES})
target_include_directories(fj_engine_f32 PRIVATE csrc/engine csrc/engine/drives csrc/base)
target_link_libraries(fj_engine_f32 PUBLIC fj_ctrl_f32)
target_compile_options(fj_engine_f32 PRIVATE ${FJ_COPTS} ${FJ_F32_WARN})

# Every object library of the core: linked into the shared library, and listed in the manifest of the installed C
# sources (below). A new object library joins this list. The batched lanes (fj_batch and the lane kernels,
# FJ_LANE_OBJECTS) are linked into the shared library only: an FMU steps one model with fj_step.
set(FJ_OBJECT_LIBS fj_base fj_ctrl fj_dyn fj_plant fj_sense fj_task fj_engine fj_ctrl_f32 fj_engine_f32)
set(FJ_OBJECTS "")
foreach(t ${FJ_OBJECT_LIBS})
  list(APPEND FJ_OBJECTS $<TARGET_OBJECTS:${t}>)
endforeach()
add_library(flexjoint SHARED ${FJ_OBJECTS} ${FJ_LANE_OBJECTS})
target_link_libraries(flexjoint PUBLIC fj_engine)
# calls between the library's own functions bind inside it (no PLT indirection for the drive table's calls into
# the controllers)
target_link_options(flexjoint PRIVATE -Wl,-Bsymbolic)
if(MATH_LIBRARY)
  target_link_libraries(flexjoint PRIVATE ${MATH_LIBRARY})
endif()

# The public headers: every header of the layers but the internal ones (named *_impl.h), installed next to the
# library; the Python loader reads them all, fj.h first (docs/developing.md).
file(GLOB FJ_PUBLIC_HEADERS CONFIGURE_DEPENDS csrc/base/*.h csrc/ctrl/*.h csrc/dyn/*.h csrc/plant/*.h
  csrc/sense/*.h csrc/task/*.h csrc/engine/drives/*.h csrc/include/*.h)
list(FILTER FJ_PUBLIC_HEADERS EXCLUDE REGEX "_impl\\.h$")
# csrc/ctrl/fjc_user.h, the user-controller interface (docs/your-controller.md), is for C compilers, not the loader:
# it goes with the whole controller library (headers, internal ones included, and sources) into include/ctrl/, what
# a user controller is compiled against at run time and what `flexjoint embedded` cross-compiles; the QEMU
# runner's files go into include/embedded/.
list(FILTER FJ_PUBLIC_HEADERS EXCLUDE REGEX "/fjc_user\\.h$")
file(GLOB FJ_CTRL_FILES CONFIGURE_DEPENDS csrc/ctrl/*.h csrc/ctrl/*.c)
set(FJ_EMBEDDED_FILES embedded/startup.c embedded/mps2.ld embedded/fjc_systick.h embedded/fjc_user_runner.c)

# The C sources, for the FMU exporter (src/flexjoint/export/, docs/fmi.md): every FMU carries them in its sources/
# and its binary is compiled from them with the machine's compiler. Installed with the package (csrc/, the FMU wrapper
# csrc/fmi/ and the internal headers included; the generated drive table as csrc/generated/fj_drive_table.c) with a
# manifest of what each object library of FJ_OBJECT_LIBS compiles and how: one line per library,
# "<target> TAB <compile definitions> TAB <sources relative to csrc/>" (lists separated by ";"; the definitions with
# those the library gets from the libraries it links, e.g. FJC_SINGLE_PRECISION of fj_engine_f32), and the line
# "copts TAB <FJ_COPTS>". A source of two libraries (the drive adapters: fj_engine and fj_engine_f32) is listed twice.
set(FJ_MANIFEST "copts\t${FJ_COPTS}\n")
foreach(t ${FJ_OBJECT_LIBS})
  get_target_property(srcs ${t} SOURCES)
  set(rels "")
  foreach(s ${srcs})
    get_filename_component(s "${s}" ABSOLUTE BASE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")
    get_filename_component(dir "${s}" DIRECTORY)
    if(dir STREQUAL FJ_GENERATED)
      get_filename_component(name "${s}" NAME)
      list(APPEND rels "generated/${name}")
    else()
      file(RELATIVE_PATH rel "${CMAKE_CURRENT_SOURCE_DIR}/csrc" "${s}")
      if(rel MATCHES "^\\.\\.")
        message(FATAL_ERROR "${t}: the source ${s} is outside csrc/ (the FMU exporter installs csrc/ only)")
      endif()
      list(APPEND rels "${rel}")
    endif()
  endforeach()
  string(APPEND FJ_MANIFEST "${t}\t$<TARGET_PROPERTY:${t},COMPILE_DEFINITIONS>\t${rels}\n")
endforeach()
file(GENERATE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/fj_sources.txt" CONTENT "${FJ_MANIFEST}")
install(DIRECTORY csrc/ DESTINATION flexjoint/csrc FILES_MATCHING PATTERN "*.c" PATTERN "*.h")
install(FILES "${FJ_GENERATED}/fj_drive_table.c" DESTINATION flexjoint/csrc/generated)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/fj_sources.txt" DESTINATION flexjoint/csrc)

option(FJ_BUILD_TESTS "Build the standalone C tests" OFF)
option(FJ_BUILD_BENCH "Build the C benchmark" OFF)
option(FJ_BUILD_FUZZ "Build the C API fuzzer (tests/fuzz/fuzz_c_api.c; configure with sanitizer flags)" OFF)

# Installed in the Python package's layout (the library and the headers the loader reads): by pip through
# scikit-build-core, and by `make dev` into src/ (cmake --install build/dev --prefix src).
install(TARGETS flexjoint LIBRARY DESTINATION flexjoint RUNTIME DESTINATION flexjoint)
install(FILES ${FJ_PUBLIC_HEADERS} DESTINATION flexjoint/include)
install(FILES ${FJ_CTRL_FILES} DESTINATION flexjoint/include/ctrl)
install(FILES ${FJ_EMBEDDED_FILES} DESTINATION flexjoint/include/embedded)

if(FJ_BUILD_TESTS)
  enable_testing()
  add_executable(test_core tests/c/test_core.c)
  target_include_directories(test_core PRIVATE tests/c)
  target_link_libraries(test_core PRIVATE flexjoint ${MATH_LIBRARY})
  add_test(NAME core COMMAND test_core)
  # the batched lanes against the scalar engine, bit for bit (every instruction set the CPU has)
  add_executable(test_batch tests/c/test_batch.c)
  target_include_directories(test_batch PRIVATE tests/c)
  target_link_libraries(test_batch PRIVATE flexjoint ${MATH_LIBRARY})
  add_test(NAME batch COMMAND test_batch)
endif()

if(FJ_BUILD_FUZZ)
  add_executable(fuzz_c_api tests/fuzz/fuzz_c_api.c)
  target_include_directories(fuzz_c_api PRIVATE tests/c)
  target_link_libraries(fuzz_c_api PRIVATE flexjoint ${MATH_LIBRARY})
endif()

if(FJ_BUILD_BENCH)
  # Standalone engine benchmark (bench/fj_bench.c), linked to the same shared core Python loads.
  add_executable(fj_bench bench/fj_bench.c)
  target_include_directories(fj_bench PRIVATE tests/c)
  target_compile_options(fj_bench PRIVATE -O2 -Wall -Wextra)
  target_link_libraries(fj_bench PRIVATE flexjoint ${MATH_LIBRARY})
  # the batched lanes against the scalar engine, CPU time interleaved in one process (bench/fj_bench_batch.c)
  add_executable(fj_bench_batch bench/fj_bench_batch.c)
  target_include_directories(fj_bench_batch PRIVATE tests/c)
  target_compile_options(fj_bench_batch PRIVATE -O2 -Wall -Wextra)
  target_link_libraries(fj_bench_batch PRIVATE flexjoint ${MATH_LIBRARY})
endif()
