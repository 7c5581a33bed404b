# client/examples/: the README's C++ snippets as programs (each holds its snippet between
# "README snippet begins" / "ends" markers). CTest runs them: Readme.Commands (tests/readme)
# checks that every C++ snippet of README.md is in one of these files and runs them against a
# daemon; ClientExample.HelloVortexd (tests/CMakeLists.txt) runs hello_vortexd.
if(TARGET vortexd_proto)
  add_executable(hello_vortexd hello_vortexd.cpp)  # the generated stubs only
  target_link_libraries(hello_vortexd PRIVATE vortexd::proto)
endif()
if(TARGET vortexd_client)
  add_executable(hello_client hello_client.cpp)  # the C++ client library
  target_link_libraries(hello_client PRIVATE vortexd::client)
endif()
add_executable(hello_panel hello_panel.cpp)  # the panel engine in process, no gRPC
target_link_libraries(hello_panel PRIVATE vortexd::panel)
