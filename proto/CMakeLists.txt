# vortexd_proto: the one generated-code library of proto/ (messages and gRPC stubs), linked by
# the daemon, the clients and the tests. Python stubs come from the same files (client/python).
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_program(VORTEXD_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)

set(VORTEXD_PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/vortexd/v1/vortexd.proto)
set(_gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(_srcs "")
foreach(proto IN LISTS VORTEXD_PROTOS)
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${proto})
  string(REGEX REPLACE "\\.proto$" "" stem ${rel})
  set(outs ${_gen}/${stem}.pb.cc ${_gen}/${stem}.pb.h ${_gen}/${stem}.grpc.pb.cc ${_gen}/${stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}
    COMMAND protobuf::protoc
      --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
      --cpp_out=${_gen}
      --grpc_out=${_gen}
      --plugin=protoc-gen-grpc=${VORTEXD_GRPC_CPP_PLUGIN}
      ${proto}
    DEPENDS ${proto}
    COMMENT "protoc ${rel}")
  list(APPEND _srcs ${_gen}/${stem}.pb.cc ${_gen}/${stem}.grpc.pb.cc)
endforeach()

add_library(vortexd_proto ${_srcs} status_code_name.cpp)
add_library(vortexd::proto ALIAS vortexd_proto)
target_include_directories(vortexd_proto PUBLIC $<BUILD_INTERFACE:${_gen}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(vortexd_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# Generated code is not ours to lint.
target_compile_options(vortexd_proto PRIVATE -w)
set_target_properties(vortexd_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Installed for find_package(vortexd) (see the top-level CMakeLists.txt): the library, the
# generated headers and the status-name header.
set_target_properties(vortexd_proto PROPERTIES EXPORT_NAME proto)
install(TARGETS vortexd_proto EXPORT vortexdTargets ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
install(DIRECTORY ${_gen}/vortexd DESTINATION include FILES_MATCHING PATTERN "*.pb.h")
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/vortexd DESTINATION include)
