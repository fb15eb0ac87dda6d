# ICD-PICO v1 codec under sanitizers (tests/drivers/pico_codec_fuzz_main.cpp, docs/pico-link.md).
# The codec is standard C++ only, so it is built here a second time on its own, without Qt.

if(SURGEON_SANITIZE_TESTS)
  # ASan + UBSan, fixed-seed random and mutation campaign of 1,000,000 inputs.
  add_executable(pico_codec_fuzz_asan
      ${PROJECT_SOURCE_DIR}/drivers/src/pico/pico_codec.cpp
      ${CMAKE_CURRENT_LIST_DIR}/pico_codec_fuzz_main.cpp)
  target_include_directories(pico_codec_fuzz_asan PRIVATE ${PROJECT_SOURCE_DIR}/drivers/include)
  target_compile_options(pico_codec_fuzz_asan PRIVATE
      -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(pico_codec_fuzz_asan PRIVATE -fsanitize=address,undefined)
  target_link_libraries(pico_codec_fuzz_asan PRIVATE Surgeon::warnings)
  set_target_properties(pico_codec_fuzz_asan PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME pico_codec_fuzz_asan COMMAND pico_codec_fuzz_asan 1000000 20240611)
  set_tests_properties(pico_codec_fuzz_asan PROPERTIES
      ENVIRONMENT "ASAN_OPTIONS=abort_on_error=1:detect_leaks=1;UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1"
      TIMEOUT 300 LABELS "drivers;sanitizer")
endif()

# libFuzzer needs clang (-fsanitize=fuzzer). With GCC, see docs/pico-link.md for the clang++ line.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_executable(pico_codec_libfuzzer
      ${PROJECT_SOURCE_DIR}/drivers/src/pico/pico_codec.cpp
      ${CMAKE_CURRENT_LIST_DIR}/pico_codec_fuzz_main.cpp)
  target_include_directories(pico_codec_libfuzzer PRIVATE ${PROJECT_SOURCE_DIR}/drivers/include)
  target_compile_definitions(pico_codec_libfuzzer PRIVATE PICO_CODEC_LIBFUZZER)
  target_compile_options(pico_codec_libfuzzer PRIVATE
      -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(pico_codec_libfuzzer PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(pico_codec_libfuzzer PRIVATE Surgeon::warnings)
  set_target_properties(pico_codec_libfuzzer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  # A short, reproducible smoke run (fixed seed and run count); longer runs by hand.
  add_test(NAME pico_codec_libfuzzer COMMAND pico_codec_libfuzzer -seed=1 -runs=200000 -max_len=400)
  set_tests_properties(pico_codec_libfuzzer PROPERTIES TIMEOUT 300 LABELS "drivers;sanitizer")
endif()
