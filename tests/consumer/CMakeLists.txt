# A project outside vortexd that uses it through find_package(vortexd) (tests/consumer/run.sh).
cmake_minimum_required(VERSION 3.25)
project(vortexd_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(vortexd 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE vortexd::client vortexd::panel vortexd::cosim)
