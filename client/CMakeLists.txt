# client/: clients of the vortexd daemon. For now the README's example over the generated stubs.
if(TARGET vortexd_proto)
  add_executable(hello_vortexd examples/hello_vortexd.cpp)
  target_link_libraries(hello_vortexd PRIVATE vortexd::proto)
endif()
