# Tests of the co-simulation master (../shared/KITE.md, "Wind and master").
add_executable(test_master test_master.cpp)
target_link_libraries(test_master PRIVATE vortexd::cosim GTest::gtest_main)
gtest_discover_tests(test_master DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
