# A project outside bimloc that uses the installed package: proves find_package(bimloc) works, and
# that asking for one module finds that module's dependencies only.
cmake_minimum_required(VERSION 3.20)
project(bimloc_consumer C CXX)
set(CMAKE_CXX_STANDARD 17)

find_package(bimloc REQUIRED COMPONENTS model)
if(DEFINED PCL_FOUND OR DEFINED OpenCV_FOUND OR DEFINED GDAL_FOUND OR TARGET embree)
  message(FATAL_ERROR "find_package(bimloc COMPONENTS model) looked for the dependencies of other modules")
endif()
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE bimloc::model)

# The top module, so that every exported target and its find_dependency are exercised too.
find_package(bimloc REQUIRED)
add_executable(consumer_all main.cpp)
target_link_libraries(consumer_all PRIVATE bimloc::registration bimloc::survey bimloc::viewer)
