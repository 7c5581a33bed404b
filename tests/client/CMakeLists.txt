# Tests of the C++ client library against the real daemon (tests/service/daemon_fixture).
if(TARGET vortexd AND TARGET vortexd_client)
  add_executable(test_client test_client.cpp ${PROJECT_SOURCE_DIR}/tests/service/daemon_fixture.cpp)
  target_link_libraries(test_client PRIVATE vortexd::client GTest::gtest_main)
  target_include_directories(test_client PRIVATE ${PROJECT_SOURCE_DIR}/tests/service)
  target_compile_definitions(test_client PRIVATE VORTEXD_DAEMON="$<TARGET_FILE:vortexd>")
  add_dependencies(test_client vortexd)
  gtest_discover_tests(test_client DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()
