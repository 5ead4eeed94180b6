# Installs vikd into a scratch prefix and runs the installed vikd_run with FG-IKD on the
# installed sample sequence from an unrelated working directory. The installed program must
# find the model and the plotting script inside the prefix (runner/resources.h), not in the
# source tree it was built from.
#   cmake -DVIKD_BINARY_DIR=... -DWORK_DIR=... -DPYTHON=... -P run_install_test.cmake
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}/elsewhere")
set(prefix "${WORK_DIR}/prefix")
execute_process(COMMAND ${CMAKE_COMMAND} --install "${VIKD_BINARY_DIR}" --prefix "${prefix}"
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed (${rc})")
endif()
foreach(f bin/vikd_run share/vikd/models/displacement.onnx share/vikd/models/model.yaml
          share/vikd/plot_results.py share/vikd/sequences/slippery_30s/imu.csv)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
set(plots false)
if(PYTHON)
  execute_process(COMMAND ${PYTHON} -c "import matplotlib" RESULT_VARIABLE no_mpl
                  OUTPUT_QUIET ERROR_QUIET)
  if(no_mpl EQUAL 0)
    set(plots true)
  endif()
endif()
execute_process(
  COMMAND ${CMAKE_COMMAND} -E env --unset=VIKD_DATA_DIR
          "${prefix}/bin/vikd_run" --sequence=${prefix}/share/vikd/sequences/slippery_30s
          --estimators=FG-IKD --out=out --plots=${plots} --python=${PYTHON}
  WORKING_DIRECTORY "${WORK_DIR}/elsewhere"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "installed vikd_run failed (${rc}):\n${err}")
endif()
file(REAL_PATH "${prefix}" real_prefix)
string(FIND "${err}" "(model ${real_prefix}/share/vikd/models/displacement.onnx)" at)
if(at EQUAL -1)
  message(FATAL_ERROR "the installed vikd_run did not use the installed model:\n${err}")
endif()
set(metrics "${WORK_DIR}/elsewhere/out/slippery_30s_seed1/FG-IKD/metrics.json")
if(NOT EXISTS "${metrics}")
  message(FATAL_ERROR "no metrics.json at ${metrics}")
endif()
file(READ "${metrics}" json)
string(JSON added GET "${json}" plugins "displacement.factors_added")
if(added LESS 100)
  message(FATAL_ERROR "FG-IKD added only ${added} displacement factors")
endif()
if(plots)
  string(FIND "${err}" "plots (${real_prefix}/share/vikd/plot_results.py)" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "the installed vikd_run did not use the installed plot script:\n${err}")
  endif()
  file(GLOB pngs "${WORK_DIR}/elsewhere/out/slippery_30s_seed1/*.png")
  if(NOT pngs)
    message(FATAL_ERROR "no plots written")
  endif()
endif()
message(STATUS "installed vikd_run: FG-IKD ok, ${added} displacement factors, plots ${plots}")
