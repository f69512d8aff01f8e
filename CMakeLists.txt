cmake_minimum_required(VERSION 3.22)
project(phevsim VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Protobuf REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FUZZYLITE REQUIRED IMPORTED_TARGET GLOBAL fuzzylite)
find_package(Torch REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)

# Run-time data (cycles, maps, vehicles, scenarios) is read from the source tree
# unless PHEVSIM_DATA_DIR points elsewhere.
set(PHEVSIM_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")

add_subdirectory(idl)
add_subdirectory(plant)
add_subdirectory(controller)
add_subdirectory(orchestrator)
add_subdirectory(services)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
