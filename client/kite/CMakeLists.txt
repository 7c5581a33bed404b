# vortexd_kite: the kite of ../shared/KITE.md (mesh in its body frame, steering mode), the
# path-following controller, and the co-simulation that couples a vortexd session with the
# kite-tether ODE (vortexd_tether) through the master (vortexd_cosim); vortexd-kite runs it.
if(TARGET vortexd_client)
  # The Clark-Y coordinates, embedded so that the program needs no data files at run time.
  set(_dat ${PROJECT_SOURCE_DIR}/server/panel/data/clark-y.dat)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_dat})
  file(READ ${_dat} VORTEXD_CLARK_Y_DAT)
  configure_file(src/clark_y.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/clark_y.cpp @ONLY)

  add_library(vortexd_kite
    src/geometry.cpp
    src/controller.cpp
    src/cosimulation.cpp
    src/steering_simulator.cpp
    src/aerodynamics_simulator.cpp
    src/kite_tether_simulator.cpp
    src/summary.cpp
    src/kite_csv.cpp
    ${CMAKE_CURRENT_BINARY_DIR}/clark_y.cpp)
  add_library(vortexd::kite ALIAS vortexd_kite)
  target_include_directories(vortexd_kite PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:include>)
  target_link_libraries(vortexd_kite PUBLIC vortexd::client vortexd::vtk_series vortexd::cosim vortexd::tether vortexd::panel)
  target_compile_features(vortexd_kite PUBLIC cxx_std_20)

  find_package(CLI11 CONFIG REQUIRED)
  add_executable(vortexd-kite vortexd_kite.cpp)
  target_link_libraries(vortexd-kite PRIVATE vortexd::kite CLI11::CLI11)
  if(TARGET vortexd)
    add_dependencies(vortexd-kite vortexd)  # started from the same bin/ when no --address
  endif()
endif()

# The plotting script goes next to vortexd-kite, where the program looks for it.
configure_file(plot_kite.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/plot_kite.py COPYONLY)
