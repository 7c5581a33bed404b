# Tests of the lumped-mass tether, the kite-tether ODE and the CVODE wrapper (../shared/KITE.md,
# "Tether", "Kite dynamics" and "Physical sanity figures for tests").
add_executable(test_tether test_tether.cpp test_kite_system.cpp)
target_link_libraries(test_tether PRIVATE vortexd::tether GTest::gtest_main)
gtest_discover_tests(test_tether DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
