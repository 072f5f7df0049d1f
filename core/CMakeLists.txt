# core: systems, networks, CLFs, controllers, the closed loop, arithmetic, model I/O.
lyap_library(lyap_core
  base/error.cc base/memory.cc base/threads.cc base/version.cc
  math/box.cc math/quadratic_range.cc math/riccati.cc math/interval_product.cc math/definite_form.cc
  systems/system_registry.cc systems/pendulum.cc systems/path_following.cc systems/problem.cc
  systems/hcw.cc systems/quadrotor2d.cc systems/cartpole.cc systems/learned_system.cc
  nn/activation.cc nn/mlp.cc nn/interval_layer.cc
  clf/sos_clf.cc clf/power_terms.cc clf/quadratic_clf.cc clf/network_clf.cc
  control/controller.cc control/network_controller.cc control/closed_loop.cc control/switching_points.cc
  model/model.cc
  io/json_reader.cc io/component_formats.cc io/model_io.cc io/atomic_file.cc io/text_file.cc)
target_link_libraries(lyap_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
# The revision is taken at build time, not configure time (cmake/git_revision.cmake), so an
# incremental build reports the commit it was built from.
set(LYAP_REVISION_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/lyap_git_revision.h)
add_custom_target(lyap_git_revision
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${LYAP_REVISION_HEADER}
          -P ${PROJECT_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${LYAP_REVISION_HEADER}
  COMMENT "lyap revision")
add_dependencies(lyap_core lyap_git_revision)
set_source_files_properties(base/version.cc PROPERTIES
  COMPILE_DEFINITIONS "LYAP_VERSION=\"${PROJECT_VERSION}\""
  INCLUDE_DIRECTORIES ${CMAKE_CURRENT_BINARY_DIR}/generated
  OBJECT_DEPENDS ${LYAP_REVISION_HEADER})
