# libFuzzer harnesses of the readers of untrusted input (clang, -DLYAP_FUZZ=ON; .ci/fuzz runs
# them for a bounded time on the seed corpus in tests/fuzz/corpus/NAME). Each feeds the bytes
# to one reader; an InputError is the expected answer to a bad input, anything else (a crash,
# a sanitizer report, another exception) is a finding. They link only what the readers need
# (the config reader's one file instead of the whole front end), to keep the instrumented
# build short.
add_executable(fuzz_model fuzz_model.cc)
target_link_libraries(fuzz_model PRIVATE lyap_core lyap_warnings)
add_executable(fuzz_box_list fuzz_box_list.cc)
target_link_libraries(fuzz_box_list PRIVATE lyap_report lyap_warnings)
add_executable(fuzz_config fuzz_config.cc ${PROJECT_SOURCE_DIR}/cli/config_file.cc)
target_link_libraries(fuzz_config PRIVATE lyap_core lyap_warnings tomlplusplus::tomlplusplus)
foreach(name fuzz_model fuzz_box_list fuzz_config)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
