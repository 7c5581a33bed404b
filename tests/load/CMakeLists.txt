# Load: a bounded load generator over localhost (load_test.cpp); Load.Kite32Clients runs it for
# 10 s (zero errors required; the figures are printed, not asserted); run_load.sh for longer.
if(TARGET vortexd AND TARGET vortexd_client)
  add_executable(load_test load_test.cpp)
  target_link_libraries(load_test PRIVATE vortexd::client)
  target_include_directories(load_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/service)
  target_compile_definitions(load_test PRIVATE VORTEXD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(load_test vortexd)
  add_test(NAME Load.Kite32Clients COMMAND load_test --clients 32 --seconds 10 --vortexd $<TARGET_FILE:vortexd>)
  set_tests_properties(Load.Kite32Clients PROPERTIES TIMEOUT 300 RUN_SERIAL ON)
  # 64 clients, each with a Step in flight, against a daemon with every limit at its default
  # (64 sessions, threads = 2 x max-sessions + 16): zero errors (issue 12: 113 spurious
  # RESOURCE_EXHAUSTED per 6,400 steps when both defaults were 64).
  add_test(NAME Load.Kite64ClientsAtTheDefaults
           COMMAND load_test --clients 64 --seconds 10 --defaults 1 --vortexd $<TARGET_FILE:vortexd>)
  set_tests_properties(Load.Kite64ClientsAtTheDefaults PROPERTIES TIMEOUT 300 RUN_SERIAL ON)
endif()
