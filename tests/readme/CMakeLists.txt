# Readme.*: every command and snippet of README.md runs as written (test_readme.py says what is
# shortened, and lists what is not run with the reason). The README's commands name
# build/release, so the tests are registered in that build only (not in build/asan etc.).
# Readme.MainJob and Readme.Tools run `cmake` on build/release (deploy/run.sh reconfigures and
# builds its targets, `cmake --install` reads it): they do not run at the same time.
get_filename_component(_readme_build ${CMAKE_BINARY_DIR} REALPATH)
get_filename_component(_readme_expected ${PROJECT_SOURCE_DIR}/build/release REALPATH)
if(NOT _readme_build STREQUAL _readme_expected OR NOT TARGET vortexd OR NOT TARGET hello_client)
  return()
endif()
foreach(_test Inventory:inventory MainJob:main_job Daemon:daemon Tools:tools)
  string(REPLACE ":" ";" _test ${_test})
  list(GET _test 0 _name)
  list(GET _test 1 _group)
  add_test(NAME Readme.${_name}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_readme.py
                   --source-dir ${PROJECT_SOURCE_DIR} --group ${_group})
  set_tests_properties(Readme.${_name} PROPERTIES TIMEOUT 1800)
endforeach()
set_tests_properties(Readme.MainJob Readme.Tools PROPERTIES RESOURCE_LOCK vortexd_build_release)
