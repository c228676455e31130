# libFuzzer harnesses (clang: -DHELICA_FUZZ=ON, scripts/fuzz.sh): one per reader of user input.
# Each feeds its bytes to the reader; a helica::Error is the reader refusing bad input, anything
# else (a crash, a sanitizer report, another exception, a hang) is a bug libFuzzer reports.
foreach(target IN ITEMS config stl checkpoint scaling_csv mjcf)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_config PRIVATE helica_mbd helica_dem)
target_link_libraries(fuzz_stl PRIVATE helica_geometry)
target_link_libraries(fuzz_checkpoint PRIVATE helica_dem)
target_link_libraries(fuzz_scaling_csv PRIVATE helica_scaling)
target_link_libraries(fuzz_mjcf PRIVATE helica_mbd)
