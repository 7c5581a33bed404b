# One test executable per unit of the panel engine. Data files from ../shared are found through
# VORTEXD_SHARED_DIR; the repository's own data through VORTEXD_SOURCE_DIR.
set(VORTEXD_PANEL_TESTS
  test_surface
  test_influence
  test_airfoil
  test_wing
  test_gmsh
  test_vtk
  test_sphere_flow
  test_validation_wing
  test_elliptic_wing
  test_unsteady
  test_invariance
  test_scene
  test_bad_geometry
  test_solve_tool
  test_deformation
  test_phases
  test_workspace
  test_format
  test_influence_batch
  test_doublet_tree
  test_converged_loads
  test_shedding
)
# Tests of the engine's internal phases include its internal headers.
set(VORTEXD_PANEL_INTERNAL_TESTS test_phases test_influence_batch test_doublet_tree)
get_filename_component(_shared "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)
foreach(t IN LISTS VORTEXD_PANEL_TESTS)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}.cpp)
    add_executable(${t} ${t}.cpp)
    target_link_libraries(${t} PRIVATE vortexd::panel GTest::gtest_main)
    target_compile_definitions(${t} PRIVATE
      VORTEXD_SHARED_DIR="${_shared}" VORTEXD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      VORTEXD_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
    if(t IN_LIST VORTEXD_PANEL_INTERNAL_TESTS)
      target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/server/panel/src)
    endif()
    gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
  endif()
endforeach()
