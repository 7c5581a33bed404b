# The vortexd daemon: the gRPC layer over vortexd_session.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  find_package(CLI11 CONFIG REQUIRED)
  find_package(spdlog REQUIRED)
  find_package(gRPC CONFIG REQUIRED)
  add_library(vortexd_service service.cpp convert.cpp metrics.cpp systemd_notify.cpp auth.cpp)
  target_include_directories(vortexd_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(vortexd_service PUBLIC vortexd::session vortexd::proto gRPC::grpc++
                        PRIVATE spdlog::spdlog)
  target_compile_definitions(vortexd_service PRIVATE VORTEXD_VERSION="${PROJECT_VERSION}")
  # The daemon as a library (include/vortexd/daemon/daemon.h): options, start, drain, wait.
  add_library(vortexd_daemon daemon.cpp daemon_options.cpp)
  target_link_libraries(vortexd_daemon PUBLIC vortexd_service PRIVATE gRPC::grpc++_reflection spdlog::spdlog)
  add_executable(vortexd main.cpp)
  target_link_libraries(vortexd PRIVATE vortexd_daemon CLI11::CLI11 spdlog::spdlog)
  # The grpc.health.v1 probe of the container image (source in server/tools/).
  add_executable(vortexd-health ${CMAKE_CURRENT_SOURCE_DIR}/../tools/vortexd_health.cpp)
  target_link_libraries(vortexd-health PRIVATE vortexd::client CLI11::CLI11)
endif()
