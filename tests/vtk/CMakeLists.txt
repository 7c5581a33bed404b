# ParaView reads vortexd's VTK XML time series (issue 18): Debian's pvpython (python3-paraview)
# under xvfb-run (xvfb, xauth), both installed by deploy/install-deps.sh.
find_program(VORTEXD_PVPYTHON pvpython)
find_program(VORTEXD_XVFB_RUN xvfb-run)
if(NOT (TARGET vortexd-kite AND TARGET vortexd-solve AND TARGET vortexd))
  return()
endif()
if(NOT (VORTEXD_PVPYTHON AND VORTEXD_XVFB_RUN))
  message(WARNING "tests/vtk: pvpython or xvfb-run not found (deploy/install-deps.sh installs "
                  "python3-paraview, xvfb and xauth); the ParaView test is not registered")
  return()
endif()
add_test(NAME Vtk.ParaViewReadsTheTimeSeries
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_paraview_check.sh ${CMAKE_BINARY_DIR}/bin
                 ${CMAKE_BINARY_DIR}/tests/python/site ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(Vtk.ParaViewReadsTheTimeSeries PROPERTIES
  FIXTURES_REQUIRED vortexd_python TIMEOUT 300)
