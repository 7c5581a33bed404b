# Authentication, isolation and TLS against the real daemon (openssl makes the certificates).
if(TARGET vortexd AND TARGET vortexd_client)
  find_package(spdlog REQUIRED)
  add_executable(test_security test_security.cpp ${PROJECT_SOURCE_DIR}/tests/service/daemon_fixture.cpp
                 ${PROJECT_SOURCE_DIR}/tests/service/in_process_daemon.cpp)
  target_link_libraries(test_security PRIVATE vortexd_daemon vortexd::client spdlog::spdlog GTest::gtest_main)
  target_include_directories(test_security PRIVATE ${PROJECT_SOURCE_DIR}/tests/service)
  target_compile_definitions(test_security PRIVATE VORTEXD_DAEMON="$<TARGET_FILE:vortexd>")
  add_dependencies(test_security vortexd)
  gtest_discover_tests(test_security DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
  # A hostile or careless client against the real binary (issue 12); about 5 s in all.
  add_executable(test_hostile_client test_hostile_client.cpp
                 ${PROJECT_SOURCE_DIR}/tests/service/daemon_fixture.cpp)
  target_link_libraries(test_hostile_client PRIVATE vortexd::client GTest::gtest_main)
  target_include_directories(test_hostile_client PRIVATE ${PROJECT_SOURCE_DIR}/tests/service)
  target_compile_definitions(test_hostile_client PRIVATE VORTEXD_DAEMON="$<TARGET_FILE:vortexd>")
  add_dependencies(test_hostile_client vortexd)
  gtest_discover_tests(test_hostile_client DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
endif()
