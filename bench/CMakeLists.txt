# bench: the benchmark (docs/benchmarks.md). lyap_bench_lib holds the suites, the results
# file, the sweep (serial, sharded or over MPI ranks), the report and the timings; the tests
# link it too. MPI (OpenMPI from Debian) is optional: without it lyap_bench runs serially and
# --shard splits a suite for any scheduler.
add_library(lyap_bench_lib STATIC suite.cc results_file.cc run_case.cc sweep.cc report.cc
  paper_tables.cc timings.cc)
target_link_libraries(lyap_bench_lib PUBLIC lyap_pipeline lyap_cli PRIVATE lyap_warnings)
string(TOUPPER "${CMAKE_BUILD_TYPE}" LYAP_BUILD_TYPE_UPPER)
set(LYAP_BUILD_DESCRIPTION "${CMAKE_BUILD_TYPE} ${CMAKE_CXX_FLAGS_${LYAP_BUILD_TYPE_UPPER}}")
if(LYAP_NATIVE)
  string(APPEND LYAP_BUILD_DESCRIPTION " -march=native")
endif()
target_compile_definitions(lyap_bench_lib PRIVATE LYAP_BUILD_DESCRIPTION="${LYAP_BUILD_DESCRIPTION}")
if(LYAP_MPI)
  find_package(MPI COMPONENTS CXX QUIET)
endif()
if(MPI_CXX_FOUND)
  target_link_libraries(lyap_bench_lib PRIVATE MPI::MPI_CXX)
  target_compile_definitions(lyap_bench_lib PUBLIC LYAP_HAVE_MPI)
  message(STATUS "lyap_bench: with MPI (${MPI_CXX_LIBRARY_VERSION_STRING})")
else()
  message(STATUS "lyap_bench: without MPI (serial sweeps and --shard)")
endif()

add_executable(lyap_bench lyap_bench.cc)
if(MPI_CXX_FOUND)
  # MPI first: Ipopt's sequential MUMPS (libdmumps_seq) defines stub MPI_Init, MPI_Send, ...,
  # and the dynamic linker takes each symbol from the first library that has it.
  target_link_libraries(lyap_bench PRIVATE MPI::MPI_CXX)
endif()
target_link_libraries(lyap_bench PRIVATE lyap_bench_lib CLI11::CLI11 lyap_warnings)
set_target_properties(lyap_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

add_executable(gemm_ceiling gemm_ceiling.cc)
target_link_libraries(gemm_ceiling PRIVATE lyap_abi Eigen3::Eigen OpenMP::OpenMP_CXX lyap_warnings)
set_target_properties(gemm_ceiling PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
