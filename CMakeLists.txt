cmake_minimum_required(VERSION 3.25)
project(lyap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LYAP_NATIVE "Tune for this CPU (-march=native); the binary then runs only on CPUs like it" ON)
option(LYAP_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(LYAP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(LYAP_BUILD_BENCH "Build the benchmark executable" ON)

find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(OpenMP REQUIRED)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
find_package(tomlplusplus 3 CONFIG REQUIRED)
find_package(CLI11 2 CONFIG REQUIRED)
find_package(NLopt 2.7 CONFIG REQUIRED)  # NLopt::nlopt, the C library (deps.md §3)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)  # Ipopt 3.11: no CMake config (deps.md §4)
find_package(SUNDIALS 6 CONFIG REQUIRED COMPONENTS cvode nvecserial sunmatrixdense sunlinsoldense)

execute_process(COMMAND git rev-parse --short HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE LYAP_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT LYAP_GIT_REVISION)
  set(LYAP_GIT_REVISION "unknown")
endif()

# One set of flags for every target: mixing -m flags across translation units that pass
# fixed-size Eigen objects is an alignment hazard (deps.md §2).
add_library(lyap_flags INTERFACE)
target_compile_options(lyap_flags INTERFACE -Wall -Wextra -Wpedantic -Wno-maybe-uninitialized
  -Wno-restrict)  # gcc 12 false positives inside std::string concatenation
target_compile_definitions(lyap_flags INTERFACE EIGEN_DONT_PARALLELIZE
  LYAP_VERSION="${PROJECT_VERSION}" LYAP_GIT_REVISION="${LYAP_GIT_REVISION}")
if(LYAP_NATIVE)
  target_compile_options(lyap_flags INTERFACE -march=native)
endif()
if(LYAP_SANITIZE)
  target_compile_options(lyap_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(lyap_flags INTERFACE -fsanitize=address,undefined)
endif()

# core -> train -> verify -> cli/bench: each library links only the stages before it.
add_library(lyap_core
  core/error.cc core/box.cc core/activation.cc core/system_registry.cc core/pendulum.cc core/path_following.cc
  core/problem.cc core/mlp.cc core/sos_clf.cc core/quadratic_clf.cc core/controller.cc
  core/riccati.cc core/closed_loop.cc core/model.cc core/model_io.cc core/atomic_file.cc
  core/network_clf.cc core/network_controller.cc)
target_include_directories(lyap_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(lyap_core PUBLIC lyap_flags Eigen3::Eigen OpenMP::OpenMP_CXX
  nlohmann_json::nlohmann_json)

add_library(lyap_verify verify/grid.cc verify/grid_verifier.cc verify/contour_area.cc verify/ipopt_verifier.cc verify/level_set.cc
  verify/internal/closed_loop_nlp.cc verify/simulator.cc verify/initial_states.cc verify/structured_sup.cc
  verify/sound_verifier.cc verify/boundary_level.cc verify/local_certificate.cc verify/sound_certificate.cc)
target_link_libraries(lyap_verify PUBLIC lyap_core PRIVATE PkgConfig::IPOPT NLopt::nlopt
  SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)

add_library(lyap_train train/adam.cc train/clf_loss.cc train/trainer_options.cc train/trainer.cc
  train/methods.cc train/lqr_baseline.cc train/baseline_loop.cc train/nlc_loss.cc train/nlc_trainer.cc
  train/lsnnc_loss.cc train/lsnnc.cc train/counterexamples.cc)
target_link_libraries(lyap_train PUBLIC lyap_core lyap_verify)

add_library(lyap_cli cli/lyap_cli.cc cli/config_file.cc cli/certificate.cc cli/figures.cc
  cli/simulation_files.cc cli/sound_files.cc)
target_link_libraries(lyap_cli PUBLIC lyap_train lyap_verify PRIVATE CLI11::CLI11
  tomlplusplus::tomlplusplus)

add_executable(lyap cli/main.cc)
target_link_libraries(lyap PRIVATE lyap_cli)

# The worked example of docs/adding-a-system.md: a user's own system, registered without
# touching library code, in its own front end.
add_executable(lyap_with_duffing docs/examples/duffing_main.cc)
target_link_libraries(lyap_with_duffing PRIVATE lyap_cli)

if(LYAP_BUILD_BENCH)
  add_executable(lyap_bench bench/lyap_bench.cc)
  target_link_libraries(lyap_bench PRIVATE lyap_train lyap_verify)
  string(TOUPPER "${CMAKE_BUILD_TYPE}" LYAP_BUILD_TYPE_UPPER)
  set(LYAP_BUILD_DESCRIPTION "${CMAKE_BUILD_TYPE} ${CMAKE_CXX_FLAGS_${LYAP_BUILD_TYPE_UPPER}}")
  if(LYAP_NATIVE)
    string(APPEND LYAP_BUILD_DESCRIPTION " -march=native")
  endif()
  target_compile_definitions(lyap_bench PRIVATE LYAP_BUILD_DESCRIPTION="${LYAP_BUILD_DESCRIPTION}")
endif()

if(LYAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
