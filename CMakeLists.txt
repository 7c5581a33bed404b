# vortexd: a 3-D unsteady source-doublet panel method served over gRPC.
cmake_minimum_required(VERSION 3.25)
project(vortexd VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(VORTEXD_BUILD_TESTS "Build the test suite" ON)
option(VORTEXD_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
# x86-64-v3 (AVX2 + FMA, every x86 server since 2015) makes Eigen's dense kernels 3-4x faster
# than the baseline; set to "" for the compiler's default target, or "native".
set(VORTEXD_MARCH "x86-64-v3" CACHE STRING "Value of -march (empty: compiler default)")

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
if(VORTEXD_MARCH AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  add_compile_options(-march=${VORTEXD_MARCH})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)

option(VORTEXD_BUILD_SERVICE "Build the gRPC contract, the session layer and the daemon" ON)

if(VORTEXD_BUILD_SERVICE)
  add_subdirectory(proto)
endif()
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(tether)

# find_package(vortexd) for other CMake projects: `cmake --install build/release --prefix P`,
# then CMAKE_PREFIX_PATH=P and target_link_libraries(app vortexd::client) (or vortexd::panel,
# vortexd::cosim, vortexd::proto). Tested by tests/consumer.
include(CMakePackageConfigHelpers)
install(EXPORT vortexdTargets NAMESPACE vortexd:: DESTINATION lib/cmake/vortexd FILE vortexdTargets.cmake)
configure_package_config_file(cmake/vortexdConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/vortexdConfig.cmake
  INSTALL_DESTINATION lib/cmake/vortexd)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vortexdConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vortexdConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/vortexdConfigVersion.cmake
  DESTINATION lib/cmake/vortexd)

if(VORTEXD_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
  add_subdirectory(tests/readme)  # Readme.*: the README's commands and snippets, run
endif()
