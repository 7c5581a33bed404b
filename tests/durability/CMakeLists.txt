# Durability: record format, SQLite store, recovery, eviction (unit, in process); the crash test
# (SIGKILL of the real daemon at random moments) and the corruption test (Python, /usr/bin/python3).
if(TARGET vortexd_service AND TARGET vortexd)
  find_package(SQLite3 REQUIRED)
  add_executable(test_durability test_durability.cpp)
  target_link_libraries(test_durability PRIVATE vortexd_service vortexd::session SQLite::SQLite3 GTest::gtest_main)
  target_compile_definitions(test_durability PRIVATE VORTEXD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(test_durability DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()
if(TARGET vortexd)
  # >= 20 SIGKILLs at random moments (about 15 s); more with tests/durability/soak.sh.
  add_test(NAME Durability.CrashKill
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/crash_test.py --vortexd $<TARGET_FILE:vortexd> --kills 25)
  add_test(NAME Durability.CorruptSessionIsDataLoss
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/corruption_test.py --vortexd $<TARGET_FILE:vortexd>)
  # A store of record format version 1 (data/v1) is recovered and continues as a fresh replay
  # of its calls in the same daemon (to 1e-9: the old build's last bits are not this build's).
  add_test(NAME Durability.FormatVersion1StoreContinues
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/format_v1_test.py --vortexd $<TARGET_FILE:vortexd>)
  set_tests_properties(Durability.CrashKill Durability.CorruptSessionIsDataLoss
                       Durability.FormatVersion1StoreContinues PROPERTIES TIMEOUT 180)
endif()
if(TARGET vortexd_service)
  # Not a test: prints the cost of persistence per Step (see the file's header).
  add_executable(bench_persistence bench_persistence.cpp)
  target_link_libraries(bench_persistence PRIVATE vortexd_service vortexd::session)
  target_include_directories(bench_persistence PRIVATE ${PROJECT_SOURCE_DIR}/tests/service)
  target_compile_definitions(bench_persistence PRIVATE VORTEXD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
