# libFuzzer targets, one per reader (docs/robustness.md "Fuzzing and sanitizers"). Included from
# the top-level CMakeLists.txt only with VIKD_BUILD_FUZZERS=ON, which also compiles every vikd
# module with -fsanitize=fuzzer-no-link,address,undefined so that the fuzzer sees their
# coverage. scripts/run_fuzzers.sh configures, builds and runs them; the corpus replay test
# (test/CMakeLists.txt) runs the same entries over fuzz/corpus/ in normal builds.
add_library(vikd_fuzz_support STATIC fuzz_support.cc)
target_compile_options(vikd_fuzz_support PRIVATE ${VIKD_WARNINGS})
target_compile_definitions(vikd_fuzz_support PRIVATE VIKD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(vikd_fuzz_support PUBLIC vikd_core gflags)

file(GLOB vikd_fuzz_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_fuzzer.cc")
set(VIKD_FUZZ_TARGETS "")
foreach(src IN LISTS vikd_fuzz_sources)
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_fuzzer$" "" target_name ${name})
  add_executable(vikd_fuzz_${target_name} ${src})
  target_compile_options(vikd_fuzz_${target_name} PRIVATE ${VIKD_WARNINGS})
  target_link_libraries(vikd_fuzz_${target_name} PRIVATE vikd_fuzz_support vikd_io vikd_robot
                        vikd_evaluation vikd_learning -fsanitize=fuzzer)
  list(APPEND VIKD_FUZZ_TARGETS vikd_fuzz_${target_name})
endforeach()
add_custom_target(vikd_fuzzers DEPENDS ${VIKD_FUZZ_TARGETS})
