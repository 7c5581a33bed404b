if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/vortexd_solve.cpp)
  # CLI11 is header-only (Debian: libcli11-dev).
  find_package(CLI11 CONFIG REQUIRED)
  add_executable(vortexd-solve vortexd_solve.cpp)
  target_link_libraries(vortexd-solve PRIVATE vortexd::panel CLI11::CLI11)
endif()
