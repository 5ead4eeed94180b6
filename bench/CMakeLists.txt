find_package(benchmark REQUIRED)
file(GLOB bench_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc")
if(bench_sources)
  add_executable(vikd_bench ${bench_sources})
  target_compile_options(vikd_bench PRIVATE ${VIKD_WARNINGS})
  target_link_libraries(vikd_bench PRIVATE vikd benchmark::benchmark benchmark::benchmark_main)
  target_compile_definitions(vikd_bench PRIVATE VIKD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             VIKD_SHARED_DIR="${VIKD_SHARED_DIR}")
endif()

# The image front-end alone (bench/tracker_bench.cc, docs/vision.md): it needs only the vision
# and io modules, so it builds without the estimators; its rows are in vikd_bench too.
add_executable(vikd_tracker_bench tracker_bench.cc)
target_compile_options(vikd_tracker_bench PRIVATE ${VIKD_WARNINGS})
target_link_libraries(vikd_tracker_bench PRIVATE vikd_vision vikd_io benchmark::benchmark
                      benchmark::benchmark_main)
target_compile_definitions(vikd_tracker_bench PRIVATE VIKD_SHARED_DIR="${VIKD_SHARED_DIR}")
