# Integration tests over localhost: each test starts the real vortexd binary on a free port.
if(TARGET vortexd AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_service.cpp)
  add_executable(test_service test_service.cpp daemon_fixture.cpp)
  target_link_libraries(test_service PRIVATE vortexd::client vortexd::session GTest::gtest_main)
  target_include_directories(test_service PRIVATE ${PROJECT_SOURCE_DIR}/tests/panel ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(test_service PRIVATE VORTEXD_DAEMON="$<TARGET_FILE:vortexd>"
    VORTEXD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_service vortexd)
  gtest_discover_tests(test_service DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()
