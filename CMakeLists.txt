cmake_minimum_required(VERSION 3.20)
project(rbcflow VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(RBCFLOW_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RBCFLOW_BENCHMARKS "Build the Google Benchmark micro-benchmarks" ON)
option(RBCFLOW_NATIVE "Tune for the build machine (-march=native)" ON)
option(RBCFLOW_MPI "Split the box over MPI ranks (mpirun) when MPI is found" ON)
option(RBCFLOW_SINGLE "Store and compute the fluid's fields in single precision" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(OpenMP REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
if(RBCFLOW_MPI)
  find_package(MPI COMPONENTS CXX)
endif()

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(RBCFLOW_NATIVE AND NOT RBCFLOW_SANITIZE)
  add_compile_options(-march=native)
endif()
if(RBCFLOW_SINGLE)
  # The fields are stored in float; collide's arithmetic is done in double (the finite-difference
  # passes' in float, lattice/real.hpp): every store narrows, by design.
  add_compile_definitions(RBCFLOW_SINGLE)
  add_compile_options(-Wno-float-conversion)
endif()
if(RBCFLOW_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# One library per concern (docs/style.md); arrows run lattice, geometry, ibm <- fluid <- io <- app.
add_library(rbcflow_lattice INTERFACE)
target_include_directories(rbcflow_lattice INTERFACE ${CMAKE_SOURCE_DIR}/src)

add_library(rbcflow_geometry STATIC src/geometry/pipe.cpp)
target_include_directories(rbcflow_geometry PUBLIC ${CMAKE_SOURCE_DIR}/src)

add_library(rbcflow_ibm STATIC src/ibm/kernels.cpp)
target_include_directories(rbcflow_ibm PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(rbcflow_ibm PUBLIC OpenMP::OpenMP_CXX)

# The membrane: mesh, shapes, energies and forces; no lattice or fluid headers (docs/style.md).
add_library(rbcflow_membrane STATIC
  src/membrane/mesh.cpp
  src/membrane/shape.cpp
  src/membrane/energy.cpp)
target_include_directories(rbcflow_membrane PUBLIC ${CMAKE_SOURCE_DIR}/src)

add_library(rbcflow_fluid STATIC
  src/fluid/walls.cpp
  src/fluid/grid.cpp
  src/fluid/phase_field.cpp
  src/fluid/two_phase.cpp
  src/fluid/kernel_fast.cpp
  src/fluid/analytic.cpp)
target_link_libraries(rbcflow_fluid PUBLIC rbcflow_lattice rbcflow_geometry rbcflow_ibm OpenMP::OpenMP_CXX)

# The membranes in the fluid: trilinear spreading and interpolation, flags, phi from the meshes.
add_library(rbcflow_coupling STATIC src/coupling/coupling.cpp)
target_link_libraries(rbcflow_coupling PUBLIC rbcflow_fluid rbcflow_membrane)

configure_file(src/app/version.hpp.in ${CMAKE_BINARY_DIR}/generated/app/version.hpp @ONLY)

add_library(rbcflow_io STATIC
  src/io/case.cpp
  src/io/checkpoint.cpp
  src/io/files.cpp
  src/io/vtk.cpp
  src/io/csv.cpp
  src/io/vtp.cpp)
target_link_libraries(rbcflow_io PUBLIC rbcflow_fluid rbcflow_geometry rbcflow_membrane
                      tomlplusplus::tomlplusplus)

# What this machine can do (memory bandwidth, FMA peak), for rbcflow bench.
add_library(rbcflow_perf STATIC src/perf/machine.cpp)
target_include_directories(rbcflow_perf PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(rbcflow_perf PUBLIC OpenMP::OpenMP_CXX)

add_library(rbcflow_app STATIC
  src/app/bench.cpp
  src/app/cli.cpp
  src/app/simulation.cpp
  src/app/progress.cpp
  src/app/mesh_command.cpp
  src/app/sweep.cpp)
target_include_directories(rbcflow_app PUBLIC ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(rbcflow_app PUBLIC rbcflow_io rbcflow_coupling rbcflow_perf CLI11::CLI11 PRIVATE nlohmann_json::nlohmann_json)

add_executable(rbcflow src/app/main.cpp)
target_link_libraries(rbcflow PRIVATE rbcflow_app)

# The box split into slabs along x over MPI ranks (docs/running-on-a-cluster.md).
if(RBCFLOW_MPI AND MPI_CXX_FOUND)
  add_library(rbcflow_parallel STATIC src/parallel/mpi_exchange.cpp)
  target_link_libraries(rbcflow_parallel PUBLIC rbcflow_fluid MPI::MPI_CXX)
  target_link_libraries(rbcflow PRIVATE rbcflow_parallel)
  target_compile_definitions(rbcflow PRIVATE RBCFLOW_HAVE_MPI)
  set(RBCFLOW_HAVE_MPI ON)
  message(STATUS "rbcflow: MPI found, mpirun splits the box into slabs along x")
else()
  set(RBCFLOW_HAVE_MPI OFF)
  message(STATUS "rbcflow: built without MPI (one process per run)")
endif()

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(RBCFLOW_BENCHMARKS AND NOT RBCFLOW_SANITIZE)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(benches)
  endif()
endif()
