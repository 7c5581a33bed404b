# Durability: record format, SQLite store, recovery, eviction (unit, in process); the crash test
# (SIGKILL of the real daemon at random moments) and the corruption test (Python, /usr/bin/python3).
if(TARGET vortexd_service AND TARGET vortexd)
  find_package(SQLite3 REQUIRED)
  add_executable(test_durability test_durability.cpp)
  target_link_libraries(test_durability PRIVATE vortexd_service vortexd::session SQLite::SQLite3 GTest::gtest_main)
  gtest_discover_tests(test_durability DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()
