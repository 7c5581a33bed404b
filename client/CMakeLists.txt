# client/: clients of the vortexd daemon: the C++ client library vortexd_client (vortexd::client)
# and the README's examples (examples/).
if(TARGET vortexd_proto)
  add_library(vortexd_client src/client.cpp src/health.cpp src/local_daemon.cpp)
  add_library(vortexd::client ALIAS vortexd_client)
  target_include_directories(vortexd_client PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:include>)
  target_link_libraries(vortexd_client PUBLIC vortexd::proto Eigen3::Eigen)
  target_compile_features(vortexd_client PUBLIC cxx_std_20)
  set_target_properties(vortexd_client PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()

# ParaView time series of any session (vtk_series.h): the client and the panel library's
# VTK XML writer (no gRPC in the latter).
if(TARGET vortexd_client)
  add_library(vortexd_vtk_series src/vtk_series.cpp)
  add_library(vortexd::vtk_series ALIAS vortexd_vtk_series)
  target_link_libraries(vortexd_vtk_series PUBLIC vortexd::client vortexd::panel)
endif()

# The README's C++ snippets as programs: hello_vortexd (stubs), hello_client, hello_panel.
add_subdirectory(examples)

# Co-simulation master of the paper (adaptive step with rollback); needs no gRPC.
add_library(vortexd_cosim src/master.cpp)
add_library(vortexd::cosim ALIAS vortexd_cosim)
target_include_directories(vortexd_cosim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(vortexd_cosim PUBLIC Eigen3::Eigen)
target_compile_features(vortexd_cosim PUBLIC cxx_std_20)
set_target_properties(vortexd_cosim PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Installed for find_package(vortexd) (see the top-level CMakeLists.txt): vortexd::client (with
# vortexd::proto) and vortexd::cosim, and their headers.
set_target_properties(vortexd_cosim PROPERTIES EXPORT_NAME cosim)
install(TARGETS vortexd_cosim EXPORT vortexdTargets ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/vortexd/cosim DESTINATION include/vortexd)
if(TARGET vortexd_client)
  set_target_properties(vortexd_client PROPERTIES EXPORT_NAME client)
  install(TARGETS vortexd_client EXPORT vortexdTargets ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/vortexd/client DESTINATION include/vortexd)
endif()

# The tethered-kite co-simulation (KITE.md): kite mesh, controller, coupling, vortexd-kite.
add_subdirectory(kite)
