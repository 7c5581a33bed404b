include(GoogleTest)
add_subdirectory(panel)
add_subdirectory(tether)
add_subdirectory(cosim)
if(VORTEXD_BUILD_SERVICE)
  add_subdirectory(session)
  add_subdirectory(service)
  add_subdirectory(client)
  add_subdirectory(kite)
  add_subdirectory(python)
  add_subdirectory(deploy)
  add_subdirectory(durability)
  add_subdirectory(security)
  add_subdirectory(fuzz)
  add_subdirectory(load)
  add_subdirectory(vtk)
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
if(TARGET vortexd AND TARGET vortexd_client)
  # Another CMake project builds against the installed vortexd with find_package(vortexd).
  # The consumer is built with this build's compiler and global flags, as a real consumer of a
  # sanitized build must be (the sanitizer runtimes come with -fsanitize at link time).
  add_test(NAME Consumer.FindPackage
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${CMAKE_BINARY_DIR} $<TARGET_FILE:vortexd>
                   ${CMAKE_CXX_COMPILER} "${CMAKE_CXX_FLAGS}" "${CMAKE_EXE_LINKER_FLAGS}")
  set_tests_properties(Consumer.FindPackage PROPERTIES TIMEOUT 300)
endif()
