# vortexd_panel: the 3-D unsteady source-doublet panel method as a plain C++ library.
# Public headers live in include/vortexd/panel/; sources in src/. No gRPC here.
set(VORTEXD_PANEL_SOURCES
  src/surface.cpp
  src/influence.cpp
  src/influence_batch.cpp
  src/body.cpp
  src/airfoil.cpp
  src/wing.cpp
  src/sphere.cpp
  src/gmsh.cpp
  src/atomic_file.cpp
  src/vtk.cpp
  src/vtk_xml.cpp
  src/wake.cpp
  src/velocity_field.cpp
  src/doublet_tree.cpp
  src/format.cpp
  src/options.cpp
  src/engine.cpp
  src/body_cache.cpp
  src/mode_table.cpp
  src/preconditioner.cpp
  src/assembly.cpp
  src/linear_solve.cpp
  src/surface_pressure.cpp
  src/workspace.cpp
  src/solver.cpp
  src/loads.cpp
)
set(_present "")
foreach(f IN LISTS VORTEXD_PANEL_SOURCES)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${f})
    list(APPEND _present ${f})
  endif()
endforeach()
add_library(vortexd_panel ${_present})
add_library(vortexd::panel ALIAS vortexd_panel)
target_include_directories(vortexd_panel PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
# SLEEF (Debian's libsleef-dev): the vectorised atan2 and log of the batched kernels
# (src/influence_batch.cpp). Linked by name, so that the installed package asks for -lsleef.
find_path(VORTEXD_SLEEF_INCLUDE sleef.h REQUIRED)
find_library(VORTEXD_SLEEF_LIBRARY sleef REQUIRED)
target_include_directories(vortexd_panel PRIVATE ${VORTEXD_SLEEF_INCLUDE})
target_link_libraries(vortexd_panel PUBLIC Eigen3::Eigen PRIVATE OpenMP::OpenMP_CXX sleef)
target_compile_features(vortexd_panel PUBLIC cxx_std_20)
set_target_properties(vortexd_panel PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Installed for find_package(vortexd) (see the top-level CMakeLists.txt).
set_target_properties(vortexd_panel PROPERTIES EXPORT_NAME panel)
install(TARGETS vortexd_panel EXPORT vortexdTargets ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/vortexd DESTINATION include)
