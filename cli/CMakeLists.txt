# cli: the `lyap` front end: CLI11 and toml++ parsing, one file per subcommand
# (commands/), the gnuplot figures. The work itself is the library's (lyap_pipeline,
# lyap_verify).
lyap_library(lyap_cli lyap_cli.cc config_file.cc figures.cc gnuplot.cc commands/common.cc
  commands/systems.cc commands/train.cc commands/verify.cc commands/simulate.cc commands/plot.cc)
target_link_libraries(lyap_cli PUBLIC lyap_pipeline lyap_verify PRIVATE CLI11::CLI11
  tomlplusplus::tomlplusplus)

add_executable(lyap main.cc)
target_link_libraries(lyap PRIVATE lyap_cli lyap_warnings)
# build/lyap, where README.md and .ci/demo run it.
set_target_properties(lyap PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
