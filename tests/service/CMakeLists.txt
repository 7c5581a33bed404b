# Integration tests over localhost: the real vortexd binary on a free port, or the daemon library.
# Tests where a process is not the point start the daemon library in process instead
# (in_process_daemon.h); test_daemon.cpp tests that library itself (options, start, drain).
if(TARGET vortexd AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_service.cpp)
  find_package(spdlog REQUIRED)
  add_executable(test_service test_service.cpp test_daemon.cpp test_call_pool.cpp daemon_fixture.cpp
                 in_process_daemon.cpp)
  target_link_libraries(test_service PRIVATE vortexd_daemon vortexd::client vortexd::session spdlog::spdlog
                        GTest::gtest_main)
  target_include_directories(test_service PRIVATE ${PROJECT_SOURCE_DIR}/tests/panel ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(test_service PRIVATE VORTEXD_DAEMON="$<TARGET_FILE:vortexd>"
    VORTEXD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_service vortexd)
  gtest_discover_tests(test_service DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()
