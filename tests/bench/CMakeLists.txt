find_package(benchmark REQUIRED)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_panel.cpp)
  add_executable(bench_panel bench_panel.cpp)
  target_link_libraries(bench_panel PRIVATE vortexd::panel benchmark::benchmark OpenMP::OpenMP_CXX)
endif()
# bench_service: Step through the real daemon over localhost gRPC against the same step in process.
if(TARGET vortexd AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_service.cpp)
  add_executable(bench_service bench_service.cpp ${PROJECT_SOURCE_DIR}/tests/service/daemon_fixture.cpp)
  target_link_libraries(bench_service PRIVATE vortexd::client vortexd::panel benchmark::benchmark)
  target_include_directories(bench_service PRIVATE ${PROJECT_SOURCE_DIR}/tests/service)
  target_compile_definitions(bench_service PRIVATE VORTEXD_DAEMON="$<TARGET_FILE:vortexd>"
    VORTEXD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(bench_service vortexd)
endif()
# bench_kite: one panel step of the KITE.md kite in process (rigid / deforming, prescribed / free).
if(TARGET vortexd_kite AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_kite.cpp)
  add_executable(bench_kite bench_kite.cpp)
  target_link_libraries(bench_kite PRIVATE vortexd::kite vortexd::panel benchmark::benchmark)
endif()
