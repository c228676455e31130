cmake_minimum_required(VERSION 3.24)
project(helica VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HELICA_NATIVE "Compile for the build machine's CPU (-march=native)" OFF)
option(HELICA_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HELICA_BUILD_BENCHMARKS "Build Google Benchmark micro-benchmarks" ON)

find_package(OpenMP REQUIRED)
# MPI for runs and studies over several processes (docs/cluster.md); optional: without it the
# build has one rank and everything else works the same.
option(HELICA_MPI "Build with MPI when it is found" ON)
set(HELICA_WITH_MPI OFF)
if(HELICA_MPI)
  find_package(MPI COMPONENTS CXX QUIET)
  if(MPI_CXX_FOUND)
    set(HELICA_WITH_MPI ON)
  endif()
endif()
message(STATUS "helica: MPI ${HELICA_WITH_MPI}")
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

add_compile_options(-Wall -Wextra -Wpedantic)
if(HELICA_NATIVE)
  # The machine's own instruction set; the batched contact kernel then needs no per-ISA clones.
  add_compile_options(-march=native)
  add_compile_definitions(HELICA_NATIVE_BUILD)
endif()
# Determinism: no fast-math (it reorders sums); FMA contraction is pinned off so that
# results do not depend on whether the compiler fused a multiply-add.
add_compile_options(-ffp-contract=off)
# sqrt without errno: lets the batched contact kernel vectorise; results are unchanged.
add_compile_options(-fno-math-errno)

# Every subsystem is one folder with one static library, named helica_<folder>.
set(HELICA_SUBSYSTEMS core parallel materials io geometry dem analysis rft scaling mbd app)
foreach(sub IN LISTS HELICA_SUBSYSTEMS)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${sub}/CMakeLists.txt)
    add_subdirectory(src/${sub})
  endif()
endforeach()
add_subdirectory(src/cli)

if(HELICA_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(HELICA_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
    add_subdirectory(bench)
  endif()
endif()
