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

# Starvation (issue 12): idle reflection streams, unread answers and rapid reset from a raw
# HTTP/2 client (python3-h2) beside a well-behaved one, the call pool's limits and health, and
# reflection behind tokens. About 25 s.
if(TARGET vortexd)
  find_program(VORTEXD_NGINX_FOR_SECURITY nginx PATHS /usr/sbin /usr/local/sbin REQUIRED)
  add_test(NAME Security.Starvation
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_starvation.py --vortexd $<TARGET_FILE:vortexd>
                   --nginx ${VORTEXD_NGINX_FOR_SECURITY})
  set_tests_properties(Security.Starvation PROPERTIES TIMEOUT 180)
  # Unparsable and oversized requests: the right code, and their memory given back (12 s).
  add_test(NAME Security.RefusedMessages
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_refused_messages.py --vortexd $<TARGET_FILE:vortexd>)
  set_tests_properties(Security.RefusedMessages PROPERTIES TIMEOUT 120)
endif()
