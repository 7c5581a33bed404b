# Tests of the Python client (client/python) with pytest against the real daemon.
#
# Python.Install (fixture setup) pip-installs client/python offline into ${site} (a copy of the
# source is built, so the source tree stays clean); every Python.<module> test then imports the
# installed package from there (PYTHONPATH) and starts its own vortexd on a free port.
# Interpreter: Debian's /usr/bin/python3 (python3-grpcio, -protobuf, -numpy, -pytest, ...).
set(VORTEXD_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with Debian's grpcio, protobuf, numpy, pytest")
find_program(VORTEXD_PROTOC protoc)
find_program(VORTEXD_GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(NOT (TARGET vortexd AND TARGET vortexd_client))
  return()
endif()
execute_process(COMMAND ${VORTEXD_PYTHON} -c "import grpc, google.protobuf, numpy, pytest"
                RESULT_VARIABLE _py_ok OUTPUT_QUIET ERROR_QUIET)
if(NOT _py_ok EQUAL 0)
  message(WARNING "tests/python: ${VORTEXD_PYTHON} lacks grpc/protobuf/numpy/pytest "
                  "(deploy/install-deps.sh); the Python client tests are not registered")
  return()
endif()

# The C++ side of the bit-identity check and of client/python/bench/bench_step.py.
add_executable(vortexd_py_reference reference_client.cpp)
target_link_libraries(vortexd_py_reference PRIVATE vortexd::client)
target_include_directories(vortexd_py_reference PRIVATE ${PROJECT_SOURCE_DIR}/tests/service)

set(site ${CMAKE_CURRENT_BINARY_DIR}/site)
add_test(NAME Python.Install
         COMMAND ${VORTEXD_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/install_package.py
                 --source ${PROJECT_SOURCE_DIR}/client/python --target ${site})
set_tests_properties(Python.Install PROPERTIES FIXTURES_SETUP vortexd_python TIMEOUT 300
                     ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")

foreach(module stubs client errors retry bit_identity cosim examples security vtk)
  add_test(NAME Python.${module}
           COMMAND ${VORTEXD_PYTHON} -m pytest -p no:cacheprovider -q -rs
                   ${CMAKE_CURRENT_SOURCE_DIR}/test_${module}.py)
  set_tests_properties(Python.${module} PROPERTIES
    FIXTURES_REQUIRED vortexd_python
    TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${site};PYTHONDONTWRITEBYTECODE=1;VORTEXD_PYTHON_SITE=${site};VORTEXD_DAEMON=$<TARGET_FILE:vortexd>;VORTEXD_REFERENCE_CLIENT=$<TARGET_FILE:vortexd_py_reference>;VORTEXD_SOURCE_DIR=${PROJECT_SOURCE_DIR};VORTEXD_PROTOC=${VORTEXD_PROTOC};VORTEXD_GRPC_PYTHON_PLUGIN=${VORTEXD_GRPC_PYTHON_PLUGIN};MPLBACKEND=Agg")
endforeach()
