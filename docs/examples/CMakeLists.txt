# A user's own front end, built outside lyap's tree (docs/adding-a-system.md):
#   cmake -S docs/examples -B build-duffing -DCMAKE_PREFIX_PATH=<where lyap is installed>
# or, with lyap as a subproject, add_subdirectory(lyap) before add_subdirectory(this folder).
cmake_minimum_required(VERSION 3.25)
project(lyap_duffing_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(NOT TARGET lyap::cli)
  find_package(lyap 0.1 CONFIG REQUIRED)
endif()

add_executable(lyap_with_duffing duffing_main.cc)
target_link_libraries(lyap_with_duffing PRIVATE lyap::cli)
