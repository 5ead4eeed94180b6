# Finds the Python interpreter that imports torch (Debian's /usr/bin/python3 with
# python3-torch). The python3 first on PATH may be another interpreter without it.
function(vikd_find_python_with_torch out_var)
  set(candidates /usr/bin/python3)
  find_program(_py_on_path python3)
  if(_py_on_path)
    list(APPEND candidates ${_py_on_path})
  endif()
  foreach(py IN LISTS candidates)
    execute_process(COMMAND ${py} -c "import torch, numpy" RESULT_VARIABLE rc
                    OUTPUT_QUIET ERROR_QUIET)
    if(rc EQUAL 0)
      set(${out_var} ${py} PARENT_SCOPE)
      message(STATUS "vikd: Python with torch: ${py}")
      return()
    endif()
  endforeach()
  set(${out_var} "" PARENT_SCOPE)
  message(STATUS "vikd: no Python with torch found; training tests are skipped")
endfunction()

# Adds one GoogleTest executable per test/<dir> from all *_test.cc in it.
function(vikd_add_test_dir dir)
  file(GLOB sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc")
  if(NOT sources)
    return()
  endif()
  set(target vikd_${dir}_tests)
  add_executable(${target} ${sources})
  target_compile_options(${target} PRIVATE ${VIKD_WARNINGS})
  # Link only the module under test (and its dependencies) so modules build independently.
  if(TARGET vikd_${dir})
    set(lib vikd_${dir})
  else()
    set(lib vikd)
  endif()
  # Tests may also read sequences with the io module.
  if(TARGET vikd_io AND NOT lib STREQUAL "vikd_io")
    list(APPEND lib vikd_io)
  endif()
  target_link_libraries(${target} PRIVATE ${lib} vikd_test_support GTest::gtest GTest::gmock
                        GTest::gtest_main)
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${dir})
endfunction()
