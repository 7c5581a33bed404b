# Tests of the lumped-mass tether and the CVODE wrapper (../shared/KITE.md, "Tether" and
# "Physical sanity figures for tests").
add_executable(test_tether test_tether.cpp)
target_link_libraries(test_tether PRIVATE vortexd::tether GTest::gtest_main)
gtest_discover_tests(test_tether DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
