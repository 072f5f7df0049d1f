find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# One helper registers a test binary with CTest and labels it (Ceres' ceres_test()).
function(lyap_test name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE lyap_train lyap_verify GTest::gtest_main ${ARGN})
  target_compile_definitions(${name} PRIVATE
    LYAP_BINARY="$<TARGET_FILE:lyap>" LYAP_DUFFING_BINARY="$<TARGET_FILE:lyap_with_duffing>"
    LYAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES LABELS ${name} TIMEOUT 600)
endfunction()

lyap_test(system_test)
lyap_test(sos_clf_test)
lyap_test(controller_test)
lyap_test(riccati_test)
lyap_test(clf_loss_test)
lyap_test(closed_loop_test)
lyap_test(grid_verifier_test)
lyap_test(ipopt_verifier_test)
lyap_test(level_set_test)
lyap_test(model_io_test)
lyap_test(trainer_test)
lyap_test(cli_test)
add_dependencies(cli_test lyap lyap_with_duffing)
lyap_test(simulator_test)
find_package(PNG REQUIRED)  # reads the figures back (libpng-dev)
lyap_test(figures_test lyap_cli PNG::PNG)
