# The vortexd daemon: the gRPC layer over vortexd_session.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  find_package(CLI11 CONFIG REQUIRED)
  find_package(spdlog REQUIRED)
  find_package(gRPC CONFIG REQUIRED)
  # The standard protos the daemon serves besides its own (server reflection, and health for
  # reflection's descriptors), generated from Debian's grpc-proto: gRPC 1.51's reflection plugin
  # is a sync service that idle streams can starve (reflection_service.h), so the daemon has its
  # own and does not link grpc++_reflection (whose copy of these messages would clash).
  find_program(VORTEXD_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
  find_path(VORTEXD_GRPC_PROTO_DIR grpc/reflection/v1alpha/reflection.proto PATHS /usr/share/grpc-proto REQUIRED)
  set(_std_gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
  set(_std_srcs ${_std_gen}/grpc/reflection/v1alpha/reflection.pb.cc
      ${_std_gen}/grpc/reflection/v1alpha/reflection.grpc.pb.cc ${_std_gen}/grpc/health/v1/health.pb.cc)
  add_custom_command(
    OUTPUT ${_std_srcs} ${_std_gen}/grpc/reflection/v1alpha/reflection.pb.h
           ${_std_gen}/grpc/reflection/v1alpha/reflection.grpc.pb.h ${_std_gen}/grpc/health/v1/health.pb.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_std_gen}
    COMMAND protobuf::protoc --proto_path=${VORTEXD_GRPC_PROTO_DIR} --cpp_out=${_std_gen}
      grpc/reflection/v1alpha/reflection.proto grpc/health/v1/health.proto
    COMMAND protobuf::protoc --proto_path=${VORTEXD_GRPC_PROTO_DIR} --grpc_out=${_std_gen}
      --plugin=protoc-gen-grpc=${VORTEXD_GRPC_CPP_PLUGIN} grpc/reflection/v1alpha/reflection.proto
    DEPENDS ${VORTEXD_GRPC_PROTO_DIR}/grpc/reflection/v1alpha/reflection.proto
            ${VORTEXD_GRPC_PROTO_DIR}/grpc/health/v1/health.proto
    COMMENT "protoc grpc reflection and health")
  add_library(vortexd_std_proto STATIC ${_std_srcs})
  target_include_directories(vortexd_std_proto PUBLIC ${_std_gen})
  target_link_libraries(vortexd_std_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
  target_compile_options(vortexd_std_proto PRIVATE -w)
  set_target_properties(vortexd_std_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

  add_library(vortexd_service service.cpp call_pool.cpp convert.cpp metrics.cpp systemd_notify.cpp auth.cpp)
  target_include_directories(vortexd_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(vortexd_service PUBLIC vortexd::session vortexd::proto gRPC::grpc++
                        PRIVATE spdlog::spdlog)
  target_compile_definitions(vortexd_service PRIVATE VORTEXD_VERSION="${PROJECT_VERSION}")
  # The daemon as a library (include/vortexd/daemon/daemon.h): options, start, drain, wait.
  add_library(vortexd_daemon daemon.cpp daemon_options.cpp reflection_service.cpp memory_trimmer.cpp)
  target_link_libraries(vortexd_daemon PUBLIC vortexd_service PRIVATE vortexd_std_proto spdlog::spdlog)
  add_executable(vortexd main.cpp)
  target_link_libraries(vortexd PRIVATE vortexd_daemon CLI11::CLI11 spdlog::spdlog)
  # The grpc.health.v1 probe of the container image (source in server/tools/).
  add_executable(vortexd-health ${CMAKE_CURRENT_SOURCE_DIR}/../tools/vortexd_health.cpp)
  target_link_libraries(vortexd-health PRIVATE vortexd::client CLI11::CLI11)
endif()
