# vortexd_tether: the lumped-mass tether of ../shared/KITE.md ("Tether") and an RAII wrapper of
# SUNDIALS CVODE (BDF + Newton, dense direct linear solver). No gRPC and no panel dependency.
find_package(SUNDIALS 6.4 REQUIRED COMPONENTS cvode nvecserial sunmatrixdense sunlinsoldense)

add_library(vortexd_tether
  src/cvode.cpp
  src/tether.cpp
  src/kite.cpp
)
add_library(vortexd::tether ALIAS vortexd_tether)
target_include_directories(vortexd_tether PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(vortexd_tether
  PUBLIC Eigen3::Eigen
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)
target_compile_features(vortexd_tether PUBLIC cxx_std_20)
set_target_properties(vortexd_tether PROPERTIES POSITION_INDEPENDENT_CODE ON)
