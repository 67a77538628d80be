# libFuzzer harnesses (docs/robustness.md). Configure a separate build with clang:
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DFREEFORM_FUZZ=ON -DFREEFORM_BUILD_TESTS=OFF
# then run e.g. build-fuzz/tests/fuzz/fuzz_ply -max_total_time=600 tests/fuzz/corpus/ply
foreach(target fuzz_ply fuzz_xyz fuzz_scene fuzz_build_config fuzz_mode_file fuzz_mesh)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE FreeForm::freeform)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
