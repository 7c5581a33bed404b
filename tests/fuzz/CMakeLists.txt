# Hostile input: fuzz_service.cpp (see its header).
# - fuzz_replay (every build): the seed corpus and the regressions, once (Fuzz.ReplayCorpus).
# - fuzz_service (VORTEXD_BUILD_FUZZ=ON, clang, -fsanitize=fuzzer,address,undefined): built in
#   its own tree build/fuzz by run_fuzz.sh, which the test Fuzz.Service (label "fuzz", excluded
#   from the README's test command, run by deploy/test-sanitizers.sh) calls.
option(VORTEXD_BUILD_FUZZ "Build the libFuzzer target fuzz_service (needs clang)" OFF)
if(TARGET vortexd_service)
  find_package(spdlog REQUIRED)
  if(VORTEXD_BUILD_FUZZ)
    add_executable(fuzz_service fuzz_service.cpp)
    target_link_libraries(fuzz_service PRIVATE vortexd_service spdlog::spdlog)
    target_link_options(fuzz_service PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_replay fuzz_replay.cpp fuzz_service.cpp)
    target_link_libraries(fuzz_replay PRIVATE vortexd_service spdlog::spdlog)
    add_test(NAME Fuzz.ReplayCorpus
             COMMAND fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus ${CMAKE_CURRENT_SOURCE_DIR}/regressions)
    add_test(NAME Fuzz.Service COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh 60)
    set_tests_properties(Fuzz.Service PROPERTIES LABELS fuzz TIMEOUT 2400 RUN_SERIAL ON)
  endif()
endif()
