cmake_minimum_required(VERSION 3.16)
project(vikd VERSION 0.1.0 LANGUAGES CXX)

# vikd: legged-robot state estimation with learned inertial displacement (see README.md).
# The library is split into one static library per module (docs/architecture.md) so that each
# module builds and tests on its own; `vikd::vikd` is the umbrella target users link.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VIKD_BUILD_TESTS "Build the unit tests" ON)
option(VIKD_BUILD_APPS "Build the command-line programs" ON)
option(VIKD_BUILD_BENCH "Build the benchmarks" ON)
set(VIKD_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" CACHE PATH
    "Folder with the real reference sequences and robots (tests skip when absent)")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(VikdHelpers)
include(VikdRos1)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(glog REQUIRED)
find_package(gflags REQUIRED)
find_package(urdfdom REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d video calib3d dnn)
find_package(nlohmann_json 3.10 REQUIRED)

vikd_find_python_with_torch(VIKD_PYTHON)

set(VIKD_WARNINGS -Wall -Wextra -Werror -Wno-deprecated-declarations)

# libFuzzer targets (fuzz/, docs/robustness.md "Fuzzing and sanitizers"): every module is
# compiled with coverage instrumentation and ASan/UBSan, so this is a separate build
# (scripts/run_fuzzers.sh uses build-fuzz), never a release one.
option(VIKD_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)
if(VIKD_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "VIKD_BUILD_FUZZERS=ON needs clang with libFuzzer, the C++ compiler is "
                        "${CMAKE_CXX_COMPILER_ID} (${CMAKE_CXX_COMPILER}). Configure with "
                        "-DCMAKE_CXX_COMPILER=clang++ (Debian: apt-get install clang "
                        "libclang-rt-14-dev), or run scripts/run_fuzzers.sh.")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# Modules, bottom to top (docs/architecture.md). Each links only what it uses: the vikd modules
# it includes (PUBLIC, so their headers reach its users), third-party libraries in its headers
# (PUBLIC) and those only in its sources (PRIVATE). A module may include a module only if it is
# listed here, so a wrong include fails to build.
set(VIKD_MODULES core robot legs io imu vision learning evaluation factors optimization
    estimation filter simulation runner)
set(VIKD_DEPS_core "")
set(VIKD_DEPS_robot core)
set(VIKD_DEPS_legs core robot)
set(VIKD_DEPS_io core)
set(VIKD_PRIVATE_DEPS_io robot)
set(VIKD_DEPS_imu core)
set(VIKD_DEPS_vision core)
set(VIKD_DEPS_learning core imu)
set(VIKD_DEPS_evaluation core)
set(VIKD_DEPS_factors core imu legs vision learning)
set(VIKD_DEPS_optimization core factors)
set(VIKD_DEPS_estimation core imu legs vision learning factors optimization)
set(VIKD_DEPS_filter core imu legs learning factors estimation)
set(VIKD_DEPS_simulation core robot legs imu vision io)
set(VIKD_DEPS_runner core robot legs io imu vision learning evaluation estimation filter)
set(VIKD_THIRD_PARTY_core Eigen3::Eigen Ceres::ceres glog::glog)
set(VIKD_THIRD_PARTY_PRIVATE_robot ${urdfdom_LIBRARIES})
set(VIKD_THIRD_PARTY_io yaml-cpp)
set(VIKD_THIRD_PARTY_PRIVATE_learning yaml-cpp ${OpenCV_LIBS})
# The image front-end (vision/feature_tracker.h) takes cv::Mat, so OpenCV is public there; only the
# components it uses (KLT in video, the essential matrix in calib3d, PNG reading in imgcodecs).
set(VIKD_THIRD_PARTY_vision opencv_core opencv_imgproc opencv_imgcodecs opencv_video opencv_calib3d)
set(VIKD_THIRD_PARTY_PRIVATE_runner yaml-cpp nlohmann_json::nlohmann_json)
set(VIKD_THIRD_PARTY_evaluation nlohmann_json::nlohmann_json)
set(VIKD_MODULE_TARGETS "")
foreach(module IN LISTS VIKD_MODULES)
  if(module STREQUAL "factors")
    file(GLOB module_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/factors/*.cc")
  else()
    file(GLOB module_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/${module}/*.cc")
  endif()
  if(NOT module_sources)
    continue()
  endif()
  set(target vikd_${module})
  add_library(${target} STATIC ${module_sources})
  add_library(vikd::${module} ALIAS ${target})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_options(${target} PRIVATE ${VIKD_WARNINGS})
  foreach(scope PUBLIC PRIVATE)
    if(scope STREQUAL "PUBLIC")
      set(deps ${VIKD_DEPS_${module}})
      set(third_party ${VIKD_THIRD_PARTY_${module}})
    else()
      set(deps ${VIKD_PRIVATE_DEPS_${module}})
      set(third_party ${VIKD_THIRD_PARTY_PRIVATE_${module}})
    endif()
    set(module_deps "")
    foreach(dep IN LISTS deps)
      if(TARGET vikd_${dep})
        list(APPEND module_deps vikd_${dep})
      endif()
    endforeach()
    target_link_libraries(${target} ${scope} ${module_deps} ${third_party})
  endforeach()
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${module})
  list(APPEND VIKD_MODULE_TARGETS ${target})
endforeach()
target_include_directories(vikd_robot SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS})
target_include_directories(vikd_learning SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# The build tree's data/ and apps/ are the last place FindResource looks (runner/resources.h).
target_compile_definitions(vikd_runner PRIVATE VIKD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
# report.md names the build (runner/report.h); set on that one file so a new commit recompiles it
# alone.
include(VikdGitCommit)
vikd_git_commit("${CMAKE_CURRENT_SOURCE_DIR}" VIKD_GIT_COMMIT)
set_source_files_properties("${CMAKE_CURRENT_SOURCE_DIR}/src/runner/report.cc" PROPERTIES
  COMPILE_DEFINITIONS "VIKD_VERSION=\"${PROJECT_VERSION}\";VIKD_GIT_COMMIT=\"${VIKD_GIT_COMMIT}\"")

# ROS 1 bag import (docs/formats.md "ROS bag import"): an io-level module built only when Debian's
# ROS 1 bag and message packages are installed (cmake/VikdRos1.cmake). It stays out of vikd::vikd
# and the export, so an installed vikd needs no ROS packages; the module map still checks it.
option(VIKD_BUILD_ROSBAG "Build the ROS 1 bag importer when its Debian packages are found" ON)
list(APPEND VIKD_MODULES rosbag)
set(VIKD_DEPS_rosbag core io)
set(VIKD_PRIVATE_DEPS_rosbag robot)
if(VIKD_BUILD_ROSBAG)
  vikd_find_ros1()
  if(VIKD_HAVE_ROS1)
    file(GLOB rosbag_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/rosbag/*.cc")
    add_library(vikd_rosbag STATIC ${rosbag_sources})
    add_library(vikd::rosbag ALIAS vikd_rosbag)
    target_include_directories(vikd_rosbag PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_include_directories(vikd_rosbag SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
    target_compile_options(vikd_rosbag PRIVATE ${VIKD_WARNINGS})
    target_link_libraries(vikd_rosbag PUBLIC vikd_core vikd_io
                          PRIVATE vikd_robot vikd_ros1 yaml-cpp ${OpenCV_LIBS})
    message(STATUS "vikd: ROS 1 bag import enabled (vikd_rosbag, vikd_import_rosbag)")
  else()
    message(STATUS "vikd: ROS 1 bag import skipped (vikd_rosbag, vikd_import_rosbag and their "
                   "tests): missing ${VIKD_ROS1_MISSING}; scripts/install_deps.sh installs them")
  endif()
else()
  message(STATUS "vikd: ROS 1 bag import disabled (VIKD_BUILD_ROSBAG=OFF)")
endif()

# The module map as data for the include check (test module_map_includes): each module with
# every module it may include (its dependencies, transitively).
set(VIKD_MODULE_MAP "")
foreach(module IN LISTS VIKD_MODULES)
  set(closure ${module})
  set(frontier ${VIKD_DEPS_${module}} ${VIKD_PRIVATE_DEPS_${module}})
  while(frontier)
    list(POP_FRONT frontier dep)
    if(NOT dep IN_LIST closure)
      list(APPEND closure ${dep})
      list(APPEND frontier ${VIKD_DEPS_${dep}})
    endif()
  endwhile()
  list(JOIN closure " " closure_text)
  string(APPEND VIKD_MODULE_MAP "${module}: ${closure_text}\n")
endforeach()
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/module_map.txt" "${VIKD_MODULE_MAP}")

add_library(vikd INTERFACE)
add_library(vikd::vikd ALIAS vikd)
target_link_libraries(vikd INTERFACE ${VIKD_MODULE_TARGETS})
set_target_properties(vikd PROPERTIES EXPORT_NAME vikd)

if(VIKD_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(VIKD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
if(VIKD_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(VIKD_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# ---- install and export (find_package(vikd)) ----
install(TARGETS vikd ${VIKD_MODULE_TARGETS} EXPORT vikdTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/vikd DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/vikd)
install(FILES apps/plot_results.py DESTINATION ${CMAKE_INSTALL_DATADIR}/vikd)
install(EXPORT vikdTargets NAMESPACE vikd:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vikd)
configure_package_config_file(cmake/vikdConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/vikdConfig.cmake"
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vikd)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/vikdConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/vikdConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/vikdConfigVersion.cmake"
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vikd)
