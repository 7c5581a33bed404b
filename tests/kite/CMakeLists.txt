# vortexd-kite's summary figures and CSV columns (client/kite), no daemon needed.
if(TARGET vortexd_kite)
  add_executable(test_kite_summary test_kite_summary.cpp)
  target_link_libraries(test_kite_summary PRIVATE vortexd::kite GTest::gtest_main)
  gtest_discover_tests(test_kite_summary DISCOVERY_TIMEOUT 60)
  # The parked start (steady panel solves and the tether's statics in process).
  add_executable(test_parked_equilibrium test_parked_equilibrium.cpp)
  target_link_libraries(test_parked_equilibrium PRIVATE vortexd::kite GTest::gtest_main)
  gtest_discover_tests(test_parked_equilibrium DISCOVERY_TIMEOUT 60)
  # The mode table of the steered kite against exact rebuilds (in process).
  add_executable(test_mode_table test_mode_table.cpp)
  target_link_libraries(test_mode_table PRIVATE vortexd::kite GTest::gtest_main)
  gtest_discover_tests(test_mode_table DISCOVERY_TIMEOUT 60)
endif()
# The kite co-simulation (client/kite) against the real daemon over localhost.
if(TARGET vortexd AND TARGET vortexd_kite)
  add_executable(test_kite test_kite.cpp ${PROJECT_SOURCE_DIR}/tests/service/daemon_fixture.cpp)
  target_link_libraries(test_kite PRIVATE vortexd::kite GTest::gtest_main)
  target_include_directories(test_kite PRIVATE ${PROJECT_SOURCE_DIR}/tests/service)
  target_compile_definitions(test_kite PRIVATE VORTEXD_DAEMON="$<TARGET_FILE:vortexd>")
  add_dependencies(test_kite vortexd)
  gtest_discover_tests(test_kite DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()
if(TARGET vortexd-kite)
  # The README's main command, short: vortexd-kite with its own daemon, CSV, summary, plots.
  add_test(NAME KiteProgram.ShortFlight COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_program.sh $<TARGET_FILE:vortexd-kite>)
  set_tests_properties(KiteProgram.ShortFlight PROPERTIES TIMEOUT 300)
endif()
