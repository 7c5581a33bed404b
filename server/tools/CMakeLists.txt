if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/vortexd_solve.cpp)
  add_executable(vortexd-solve vortexd_solve.cpp)
  target_link_libraries(vortexd-solve PRIVATE vortexd::panel)
endif()
