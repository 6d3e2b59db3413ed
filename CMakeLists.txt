cmake_minimum_required(VERSION 3.18)
project(quadbench VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(QUADBENCH_BUILD_TESTS "Build the GoogleTest suite (ctest)" ${PROJECT_IS_TOP_LEVEL})
option(QUADBENCH_BUILD_PYTHON "Build the pybind11 module pyquad._core" OFF)
if(SKBUILD)
  set(QUADBENCH_BUILD_PYTHON ON)
  set(QUADBENCH_BUILD_TESTS OFF)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# xsimd (header-only) by its header: its CMake package drags in an optional xtl link.
find_path(XSIMD_INCLUDE_DIR xsimd/xsimd.hpp REQUIRED)

# The batched engine's kernels, one per instruction set, each compiled for its own
# target and chosen at run time (cpp/batch/batch.cpp), so that one build runs on any
# x86-64 or ARM CPU and uses what it has; the rest of the build keeps the compiler's
# baseline. The baseline kernel comes first: where the linker keeps one copy of an
# inline function, it is the baseline's. No fused multiply-add contraction in them:
# they keep the scalar engine's roundings.
set(QUADBENCH_KERNELS "")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(QUADBENCH_KERNELS cpp/batch/kernel_sse2.cpp cpp/batch/kernel_avx2.cpp
                        cpp/batch/kernel_avx512.cpp)
  set_source_files_properties(cpp/batch/kernel_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2")
  set_source_files_properties(cpp/batch/kernel_avx512.cpp PROPERTIES
                              COMPILE_OPTIONS "-mavx512f;-mavx2;-mfma;-Wno-uninitialized;-Wno-maybe-uninitialized")
  set(QUADBENCH_SIMD_DEFINE QUADBENCH_SIMD_X86)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  set(QUADBENCH_KERNELS cpp/batch/kernel_neon.cpp)
  set(QUADBENCH_SIMD_DEFINE QUADBENCH_SIMD_NEON)
  # AArch64 has fused multiply-add in its baseline and GCC contracts C++ by default:
  # the whole build rounds each product and sum, as the x86-64 baseline does.
  add_compile_options($<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
endif()
set(QUADBENCH_KERNEL_FLAGS "-ffp-contract=off")
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC turns the copies of a lane block's 12 states (fields <-> vectors) into memcpy,
  # whose start-up costs more than the dozen vector moves; arithmetic is unaffected.
  string(APPEND QUADBENCH_KERNEL_FLAGS " -fno-tree-loop-distribute-patterns")
endif()
set_source_files_properties(${QUADBENCH_KERNELS} PROPERTIES COMPILE_FLAGS "${QUADBENCH_KERNEL_FLAGS}")

# Three layers, each using only the ones above it: model (physics), control (laws),
# sim (scenarios, references, the loop, cost).
add_library(quadbench STATIC
  ${QUADBENCH_KERNELS}
  cpp/batch/batch.cpp
  cpp/batch/lane_consts.cpp
  cpp/model/mixing.cpp
  cpp/model/rigid_body.cpp
  cpp/model/kmath.cpp
  cpp/control/param_spec.cpp
  cpp/control/outer_loop.cpp
  cpp/control/axis_controller.cpp
  cpp/control/pid.cpp
  cpp/control/bsc.cpp
  cpp/control/ibsc.cpp
  cpp/control/smc.cpp
  cpp/control/ismc.cpp
  cpp/control/geo.cpp
  cpp/control/cascade.cpp
  cpp/control/indi.cpp
  cpp/control/error_model.cpp
  cpp/control/riccati.cpp
  cpp/control/lqr.cpp
  cpp/control/qp.cpp
  cpp/control/mpc.cpp
  cpp/control/registry.cpp
  cpp/sim/trajectory.cpp
  cpp/sim/scenario.cpp
  cpp/sim/cost.cpp
  cpp/sim/simulator.cpp
  cpp/sim/paths.cpp
  cpp/sim/dryden.cpp
  cpp/sim/sensors.cpp
  cpp/sim/disturbances.cpp)
add_library(quadbench::quadbench ALIAS quadbench)
target_include_directories(quadbench PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp)
target_link_libraries(quadbench PUBLIC Eigen3::Eigen)
target_include_directories(quadbench SYSTEM PRIVATE ${XSIMD_INCLUDE_DIR})
if(QUADBENCH_SIMD_DEFINE)
  set_source_files_properties(cpp/batch/batch.cpp PROPERTIES COMPILE_DEFINITIONS
                              ${QUADBENCH_SIMD_DEFINE})
endif()
target_compile_options(quadbench PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)

if(QUADBENCH_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_executable(quadbench_tests
    tests/cpp/test_plant.cpp
    tests/cpp/test_filter.cpp
    tests/cpp/test_outer_loop.cpp
    tests/cpp/test_controllers.cpp
    tests/cpp/test_registry.cpp
    tests/cpp/test_geo.cpp
    tests/cpp/test_cascade.cpp
    tests/cpp/test_indi.cpp
    tests/cpp/test_lqr.cpp
    tests/cpp/test_qp.cpp
    tests/cpp/test_mpc.cpp
    tests/cpp/test_scenario_parts.cpp
    tests/cpp/test_plant_ext.cpp
    tests/cpp/test_batch.cpp
    tests/cpp/test_batch_rigid.cpp
    tests/cpp/test_batch_rows.cpp
    tests/cpp/test_lane_recipe.cpp)
  target_link_libraries(quadbench_tests PRIVATE quadbench::quadbench GTest::gtest GTest::gtest_main)
  target_compile_definitions(quadbench_tests PRIVATE QUADBENCH_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  include(GoogleTest)
  gtest_discover_tests(quadbench_tests DISCOVERY_TIMEOUT 60)

  add_executable(quadbench_bench benchmarks/bench_engine.cpp)
  target_link_libraries(quadbench_bench PRIVATE quadbench::quadbench)

  # Every run's result in hex floats, to diff two builds (scripts/test_arm64.sh).
  add_executable(quadbench_dump_batch benchmarks/dump_batch.cpp)
  target_link_libraries(quadbench_dump_batch PRIVATE quadbench::quadbench)
  target_compile_definitions(quadbench_dump_batch PRIVATE
                             QUADBENCH_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
endif()

if(QUADBENCH_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core MODULE
    bindings/module.cpp
    bindings/bind_controllers.cpp
    bindings/bind_simulation.cpp
    bindings/bind_rows.cpp
    bindings/bind_lqr.cpp
    bindings/bind_mpc.cpp
    bindings/python_law.cpp
    bindings/plugin_law.cpp
    bindings/scenario_setup.cpp)
  target_link_libraries(_core PRIVATE quadbench::quadbench ${CMAKE_DL_LIBS})
  target_compile_definitions(_core PRIVATE QUADBENCH_VERSION="${PROJECT_VERSION}")
  install(TARGETS _core LIBRARY DESTINATION pyquad)
  # The headers a C++ plugin law includes (cpp/control/plugin.hpp), at the paths they use:
  # pyquad.get_include() returns pyquad/include.
  install(FILES cpp/control/plugin.hpp cpp/control/controller.hpp cpp/control/outer_loop.hpp
                cpp/control/param_spec.hpp cpp/control/reference_sample.hpp
                cpp/control/filter.hpp
          DESTINATION pyquad/include/control)
  install(FILES cpp/model/params.hpp cpp/model/plant.hpp cpp/model/kmath.hpp
          DESTINATION pyquad/include/model)
endif()
