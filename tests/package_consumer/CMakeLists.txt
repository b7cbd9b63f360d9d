# A project outside bimloc that uses the installed package: proves find_package(bimloc) works.
cmake_minimum_required(VERSION 3.20)
project(bimloc_consumer C CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(bimloc REQUIRED)
add_executable(consumer main.cpp)
# The top module, so that every exported target and find_dependency is exercised.
target_link_libraries(consumer PRIVATE bimloc::registration)
