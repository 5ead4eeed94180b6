find_package(GTest REQUIRED)
include(GoogleTest)

add_library(vikd_test_support INTERFACE)
target_include_directories(vikd_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(vikd_test_support INTERFACE
  VIKD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  VIKD_SHARED_DIR="${VIKD_SHARED_DIR}"
  VIKD_BINARY_DIR="${PROJECT_BINARY_DIR}"
  VIKD_PYTHON="${VIKD_PYTHON}")

foreach(dir core robot io legs imu vision learning evaluation factors optimization estimation filter
    simulation runner apps system)
  vikd_add_test_dir(${dir})
endforeach()

# The shipped-model test reads model.yaml's recorded metrics.
if(TARGET vikd_system_tests)
  target_link_libraries(vikd_system_tests PRIVATE yaml-cpp)
endif()

# ROS bag import (optional module): bags are written with rosbag's own API, so the tests link the
# ROS libraries too, and the simulator and runner for the sequences and the FG-IK estimate.
if(TARGET vikd_rosbag)
  vikd_add_test_dir(rosbag)
  if(TARGET vikd_rosbag_tests)
    target_link_libraries(vikd_rosbag_tests PRIVATE vikd_simulation vikd_runner vikd_ros1
                          ${OpenCV_LIBS})
    target_include_directories(vikd_rosbag_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  endif()
else()
  message(STATUS "vikd: ROS bag import tests skipped (no vikd_rosbag)")
endif()

# An outside CMake project builds against an installed copy of vikd (find_package(vikd)).
add_test(NAME cmake_consumer_find_package
  COMMAND ${CMAKE_COMMAND}
    -DVIKD_SOURCE_DIR=${PROJECT_SOURCE_DIR} -DVIKD_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/cmake_consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/cmake_consumer_work
    -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake_consumer/run_consumer_test.cmake)
set_tests_properties(cmake_consumer_find_package PROPERTIES LABELS packaging TIMEOUT 600)

# Every module includes only the modules it depends on (docs/architecture.md).
add_test(NAME module_map_includes
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DMODULE_MAP=${PROJECT_BINARY_DIR}/module_map.txt
    -P ${CMAKE_CURRENT_SOURCE_DIR}/packaging/check_module_includes.cmake)
set_tests_properties(module_map_includes PROPERTIES LABELS packaging)

# The installed programs work from the install prefix, from any working directory.
add_test(NAME install_prefix_vikd_run
  COMMAND ${CMAKE_COMMAND} -DVIKD_BINARY_DIR=${PROJECT_BINARY_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_work -DPYTHON=${VIKD_PYTHON}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/packaging/run_install_test.cmake)
set_tests_properties(install_prefix_vikd_run PROPERTIES LABELS packaging TIMEOUT 600)

# scripts/merge_summaries.py (standard library only) on vikd_run summaries (docs/scaling.md); it
# runs vikd_run on the shipped sample, so it needs no torch.
set(vikd_script_python "${VIKD_PYTHON}")
if(NOT vikd_script_python)
  find_program(VIKD_SCRIPT_PYTHON NAMES python3)
  set(vikd_script_python "${VIKD_SCRIPT_PYTHON}")
endif()
if(vikd_script_python)
  add_test(NAME merge_summaries
    COMMAND ${vikd_script_python} ${CMAKE_CURRENT_SOURCE_DIR}/python/merge_summaries_test.py)
  set_tests_properties(merge_summaries PROPERTIES LABELS python TIMEOUT 600
    ENVIRONMENT "VIKD_BUILD_DIR=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
  # scripts/ratio_table.py (scripts/oracle_sweep.sh's summary), on a made-up output tree.
  add_test(NAME ratio_table
    COMMAND ${vikd_script_python} ${CMAKE_CURRENT_SOURCE_DIR}/python/ratio_table_test.py)
  set_tests_properties(ratio_table PROPERTIES LABELS python TIMEOUT 120
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endif()

# Training pipeline (apps/train): a tiny training run, ONNX export, C++ load (needs torch).
if(VIKD_PYTHON)
  add_test(NAME python_training_pipeline
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/python/run_python_tests.sh
            ${VIKD_PYTHON} ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  set_tests_properties(python_training_pipeline PROPERTIES LABELS python TIMEOUT 900)
  # scripts/displacement_diagnosis.py (numpy): σ_eff and τ_int of known error processes.
  add_test(NAME displacement_diagnosis
    COMMAND ${VIKD_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/displacement_diagnosis_test.py)
  set_tests_properties(displacement_diagnosis PROPERTIES LABELS python TIMEOUT 120
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endif()

# The fuzz targets' entries (fuzz/, built here with the normal compiler and without libFuzzer)
# over the committed corpora: inputs that once crashed a reader stay checked in every build.
file(GLOB vikd_fuzz_replay_sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/fuzz/*_fuzzer.cc")
add_executable(vikd_fuzz_replay ${vikd_fuzz_replay_sources}
  ${PROJECT_SOURCE_DIR}/fuzz/fuzz_support.cc ${PROJECT_SOURCE_DIR}/fuzz/replay_main.cc)
target_compile_options(vikd_fuzz_replay PRIVATE ${VIKD_WARNINGS})
target_compile_definitions(vikd_fuzz_replay PRIVATE VIKD_FUZZ_REPLAY
  VIKD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(vikd_fuzz_replay PRIVATE vikd_io vikd_robot vikd_evaluation vikd_learning
                      gflags)
add_test(NAME fuzz_corpus_replay
  COMMAND vikd_fuzz_replay ${PROJECT_SOURCE_DIR}/fuzz/corpus)
set_tests_properties(fuzz_corpus_replay PROPERTIES LABELS fuzz TIMEOUT 120)
