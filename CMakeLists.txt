cmake_minimum_required(VERSION 3.25)
project(lyap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Portable by default: a binary built with -march=native runs only on CPUs like the one that
# built it. docs/timings.md says how to build native for timings.
option(LYAP_NATIVE "Tune for this CPU (-march=native)" OFF)
option(LYAP_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(LYAP_FUZZ "Build the libFuzzer harnesses of the readers (clang; tests/fuzz)" OFF)
option(LYAP_WERROR "Treat warnings as errors (the ci preset)" OFF)
option(LYAP_BUILD_TESTS "Build the GoogleTest suite" ${PROJECT_IS_TOP_LEVEL})
option(LYAP_BUILD_BENCH "Build the benchmark executable" ${PROJECT_IS_TOP_LEVEL})
option(LYAP_MPI "Build lyap_bench with MPI when OpenMPI is found (mpirun -n N lyap_bench run)" ON)
option(LYAP_BUILD_EXAMPLES "Build docs/examples (the Duffing front end)" ${PROJECT_IS_TOP_LEVEL})

# lyap's dependencies, all from Debian's packages (.ci/install-deps). The same lines are run
# here and written into the installed package config, so a project that links an installed
# lyap finds exactly what lyap was built against.
set(LYAP_FIND_DEPENDENCIES [[
find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(OpenMP REQUIRED)
find_package(nlohmann_json 3.11 CONFIG REQUIRED)
find_package(tomlplusplus 3 CONFIG REQUIRED)
find_package(CLI11 2 CONFIG REQUIRED)
# NLopt::nlopt is the C library; Debian also ships a C++ config (docs/design.md: dependencies).
find_package(NLopt 2.7 CONFIG REQUIRED)
find_package(SUNDIALS 6 CONFIG REQUIRED COMPONENTS cvode nvecserial sunmatrixdense sunlinsoldense)
# Ipopt 3.11 ships no CMake config, only pkg-config.
find_package(PkgConfig REQUIRED)
if(NOT TARGET PkgConfig::IPOPT)
  pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET GLOBAL ipopt)
endif()
]])
cmake_language(EVAL CODE "${LYAP_FIND_DEPENDENCIES}")

# Flags that must agree between lyap and whatever links it: EIGEN_DONT_PARALLELIZE and the -m
# flags (mixing -m flags across translation units that pass fixed-size Eigen objects is an
# alignment hazard, docs/design.md). Exported with the libraries.
add_library(lyap_abi INTERFACE)
add_library(lyap::abi ALIAS lyap_abi)
target_compile_definitions(lyap_abi INTERFACE EIGEN_DONT_PARALLELIZE)
if(LYAP_NATIVE)
  target_compile_options(lyap_abi INTERFACE -march=native)
endif()
if(LYAP_SANITIZE)
  target_compile_options(lyap_abi INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(lyap_abi INTERFACE -fsanitize=address,undefined)
endif()
if(LYAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LYAP_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Every library instrumented for coverage and checked by the sanitizers; the harnesses
  # link libFuzzer's main (tests/fuzz/CMakeLists.txt).
  target_compile_options(lyap_abi INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(lyap_abi INTERFACE -fsanitize=address,undefined)
endif()

# lyap's own warnings: for lyap's targets only, never passed on to a user's project.
add_library(lyap_warnings INTERFACE)
# gcc 12 false positives: -Wrestrict inside std::string concatenation, -Wstringop-overread in
# Eigen's SSE stores into a column block (portable builds).
target_compile_options(lyap_warnings INTERFACE -Wall -Wextra -Wpedantic
  $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized -Wno-restrict -Wno-stringop-overread>)
if(LYAP_WERROR)
  target_compile_options(lyap_warnings INTERFACE -Werror)
endif()

# One helper for every library: the include root is the repository root (`core/...`), the
# installed root is include/lyap.
function(lyap_library name)
  add_library(${name} ${ARGN})
  string(REPLACE "lyap_" "" short ${name})
  add_library(lyap::${short} ALIAS ${name})
  set_target_properties(${name} PROPERTIES EXPORT_NAME ${short} POSITION_INDEPENDENT_CODE ON)
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                            $<INSTALL_INTERFACE:include/lyap>)
  target_link_libraries(${name} PUBLIC lyap_abi PRIVATE $<BUILD_INTERFACE:lyap_warnings>)
  set_property(GLOBAL APPEND PROPERTY LYAP_LIBRARIES ${name})
endfunction()

# The pipeline, each library linking only those before it (docs/design.md draws the arrows):
#   core -> check (verify/grid) -> train
#   core -> check -> search (Ipopt, NLopt), sound, simulate (SUNDIALS) = verify
#   train + verify -> cli -> lyap, lyap_bench
add_subdirectory(core)
add_subdirectory(verify)
add_subdirectory(train)
add_subdirectory(cli)
if(LYAP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(LYAP_BUILD_EXAMPLES)
  # The worked example of docs/adding-a-system.md: a user's own system in its own front end,
  # built the way a user's project builds it (its own CMakeLists.txt, lyap:: targets).
  add_subdirectory(docs/examples)
endif()

if(LYAP_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(LYAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# `cmake --install build --prefix P` puts the headers under P/include/lyap, the libraries
# under P/lib and a package config under P/lib/cmake/lyap, so that a user's project says
#   find_package(lyap CONFIG REQUIRED)
#   target_link_libraries(my_front_end PRIVATE lyap::cli)
# (docs/adding-a-system.md). Tested by tests/cmake/package_test.sh (an out-of-tree build of
# the Duffing example against an installed copy, and lyap as a subproject).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

get_property(lyap_libraries GLOBAL PROPERTY LYAP_LIBRARIES)
install(TARGETS ${lyap_libraries} lyap_abi EXPORT lyapTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
if(TARGET lyap)
  install(TARGETS lyap RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
set_target_properties(lyap_abi PROPERTIES EXPORT_NAME abi)
foreach(folder core verify train cli)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${folder}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/lyap/${folder}
          FILES_MATCHING PATTERN "*.h")
endforeach()
install(EXPORT lyapTargets NAMESPACE lyap:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lyap)
# The package config: the dependencies as found above, then lyap's targets (lyap::core,
# lyap::check, lyap::train, lyap::search, lyap::sound, lyap::simulate, lyap::verify, lyap::cli).
file(WRITE ${PROJECT_BINARY_DIR}/lyapConfig.cmake "${LYAP_FIND_DEPENDENCIES}"
  "include(\"\${CMAKE_CURRENT_LIST_DIR}/lyapTargets.cmake\")\n")
write_basic_package_version_file(${PROJECT_BINARY_DIR}/lyapConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/lyapConfig.cmake ${PROJECT_BINARY_DIR}/lyapConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/lyap)
