# lyap as a subproject of a user's project: add_subdirectory(lyap), then the user's own
# front end linking lyap::cli (tests/cmake/package_test.sh).
cmake_minimum_required(VERSION 3.25)
project(lyap_as_a_subproject LANGUAGES CXX)
add_subdirectory(${LYAP_SOURCE} lyap)
add_subdirectory(${LYAP_SOURCE}/docs/examples duffing)
