# libFuzzer targets (clang only; preset "fuzz", scripts/fuzz). The whole build is instrumented
# with -fsanitize=fuzzer-no-link plus ASan/UBSan, so coverage reaches into the library.
foreach(target fuzz_sweep_config fuzz_results)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE hybridlearn)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
