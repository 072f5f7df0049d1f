find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# One helper registers a test binary with CTest and labels it (Ceres' ceres_test()) with one
# label, FOLDER/NAME, and /slow for the tests that train or run the real binary: ctest matches
# labels as regular expressions, so `-L verify` runs a folder, `-L sound_verifier` a binary and
# `-LE slow` skips the slow ones. (One label: gtest_discover_tests drops the rest of a list.)
function(lyap_test path)
  cmake_parse_arguments(ARG "SLOW" "" "LIBS" ${ARGN})
  get_filename_component(name ${path} NAME_WE)
  get_filename_component(folder ${path} DIRECTORY)
  add_executable(${name} ${path}.cc)
  target_link_libraries(${name} PRIVATE lyap_pipeline lyap_warnings GTest::gtest_main
                                        ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE
    LYAP_BINARY="$<TARGET_FILE:lyap>" LYAP_DUFFING_BINARY="$<TARGET_FILE:lyap_with_duffing>"
    LYAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set(label ${folder}/${name})
  if(ARG_SLOW)
    string(APPEND label /slow)
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS ${label} TIMEOUT 600)
endfunction()

lyap_test(core/system_test)
lyap_test(core/sos_clf_test)
lyap_test(core/power_terms_test)
lyap_test(core/controller_test)
lyap_test(core/riccati_test)
lyap_test(core/closed_loop_test)
lyap_test(core/model_io_test)
lyap_test(core/interval_test)
lyap_test(core/interval_hessian_jet_test)
lyap_test(core/quadratic_range_test)
lyap_test(core/allocation_test)
lyap_test(core/atomic_file_test)
lyap_test(core/memory_test)
lyap_test(core/jet_test)
lyap_test(core/wilson_interval_test)
lyap_test(core/random_points_test)
lyap_test(train/clf_loss_test)
lyap_test(train/volume_quadratic_test)
lyap_test(train/block_powers_test)
lyap_test(train/clf_ellipsoid_test)
lyap_test(train/trainer_test SLOW)
lyap_test(train/train_and_certify_test)
lyap_test(train/problem_defaults_test)
lyap_test(train/baselines_test)
lyap_test(train/dynamics_fit_test)
lyap_test(verify/grid_verifier_test)
lyap_test(verify/ipopt_verifier_test SLOW)
lyap_test(verify/level_set_test SLOW)
lyap_test(verify/refute_region_test)
lyap_test(verify/simulator_test)
lyap_test(verify/sound_verifier_test)
lyap_test(cli/cli_test SLOW)
add_dependencies(cli_test lyap lyap_with_duffing)
find_package(PNG REQUIRED)  # reads the figures back (libpng-dev)
lyap_test(cli/figures_test LIBS lyap_cli PNG::PNG)

if(TARGET lyap_bench)
  lyap_test(bench/bench_test SLOW LIBS lyap_bench_lib)
  target_compile_definitions(bench_test PRIVATE LYAP_BENCH_BINARY="$<TARGET_FILE:lyap_bench>")
  add_dependencies(bench_test lyap_bench)
endif()

# lyap from a user's project: installed (find_package) and as a subproject.
foreach(mode install subproject)
  add_test(NAME Package.${mode}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cmake/package_test.sh ${mode}
                   ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/package_${mode})
  set_tests_properties(Package.${mode} PROPERTIES LABELS cmake/package_test/slow TIMEOUT 600)
endforeach()
