include(GoogleTest)
add_subdirectory(panel)
add_subdirectory(tether)
add_subdirectory(cosim)
if(VORTEXD_BUILD_SERVICE)
  add_subdirectory(session)
  add_subdirectory(service)
  add_subdirectory(client)
endif()
if(VORTEXD_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(TARGET vortexd AND TARGET hello_vortexd)
  # The README's client example, run against a real daemon.
  add_test(NAME ClientExample.HelloVortexd
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/service/run_example.sh $<TARGET_FILE:vortexd>
                   $<TARGET_FILE:hello_vortexd>)
  set_tests_properties(ClientExample.HelloVortexd PROPERTIES TIMEOUT 120)
endif()
