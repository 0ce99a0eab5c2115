# libFuzzer targets (configure with the "fuzz" preset: clang, ASan + UBSan, no OpenMP).
# Run: build-fuzz/tests/fuzz/fuzz_config -max_total_time=600 tests/fuzz/corpus_config
foreach(target fuzz_config fuzz_checkpoint)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE rheodem_engine)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
