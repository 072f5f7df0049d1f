# cli: the `lyap` front end (CLI11, toml++), certificate files, figures.
lyap_library(lyap_cli lyap_cli.cc config_file.cc certificate.cc figures.cc simulation_files.cc
  sound_files.cc)
target_link_libraries(lyap_cli PUBLIC lyap_train lyap_verify PRIVATE CLI11::CLI11
  tomlplusplus::tomlplusplus)

add_executable(lyap main.cc)
target_link_libraries(lyap PRIVATE lyap_cli lyap_warnings)
