# Finds the ROS 1 bag and message libraries of Debian (librosbag-storage-dev, libsensor-msgs-dev,
# libgeometry-msgs-dev, libnav-msgs-dev, libtf2-msgs-dev, libstd-msgs-dev) without a ROS
# installation, and defines the imported target vikd_ros1 with their headers and libraries.
#
# Why not find_package(rosbag_storage) or pkg-config: Debian's catkin config of rosbag_storage
# calls find_package(pluginlib), which is the ROS 2 (ament) pluginlib and fails at configure
# time (it needs the ament_package Python module), and rosbag_storage.pc requires pluginlib.pc,
# which does not exist. The headers and libraries themselves are complete, so they are located
# directly. rosbag/bag.h includes pluginlib/class_loader.hpp, whence the ROS 2 include folders.
#
# Sets VIKD_HAVE_ROS1 (TRUE/FALSE) in the caller's scope; when FALSE, VIKD_ROS1_MISSING names
# what is absent (the Debian package in parentheses).
function(vikd_find_ros1)
  set(missing "")
  set(include_dirs "")
  # header | package suffix folder (ROS 2 packages nest their headers one level deeper) | package
  set(probes
    "rosbag/bag.h||librosbag-storage-dev"
    "ros/time.h||libroscpp-core-dev"
    "pluginlib/class_loader.hpp|pluginlib|pluginlib-dev"
    "class_loader/class_loader.hpp|class_loader|libclass-loader-dev"
    "rcpputils/shared_library.hpp|rcpputils|librcpputils-dev"
    "rcutils/types.h|rcutils|librcutils-dev"
    "ament_index_cpp/get_package_prefix.hpp|ament_index_cpp|libament-index-cpp-dev"
    "std_msgs/Float64MultiArray.h||libstd-msgs-dev"
    "sensor_msgs/Imu.h||libsensor-msgs-dev"
    "sensor_msgs/JointState.h||libsensor-msgs-dev"
    "sensor_msgs/Image.h||libsensor-msgs-dev"
    "sensor_msgs/CompressedImage.h||libsensor-msgs-dev"
    "geometry_msgs/PoseStamped.h||libgeometry-msgs-dev"
    "geometry_msgs/TransformStamped.h||libgeometry-msgs-dev"
    "geometry_msgs/WrenchStamped.h||libgeometry-msgs-dev"
    "nav_msgs/Odometry.h||libnav-msgs-dev"
    "tf2_msgs/TFMessage.h||libtf2-msgs-dev")
  foreach(probe IN LISTS probes)
    string(REPLACE "|" ";" fields "${probe}")
    list(GET fields 0 header)
    list(GET fields 1 suffix)
    list(GET fields 2 package)
    string(MAKE_C_IDENTIFIER "VIKD_ROS1_INC_${header}" var)
    if(suffix)
      find_path(${var} ${header} PATH_SUFFIXES ${suffix})
    else()
      find_path(${var} ${header})
    endif()
    mark_as_advanced(${var})
    if(${var})
      list(APPEND include_dirs ${${var}})
    else()
      list(APPEND missing "${header} (${package})")
    endif()
  endforeach()
  set(libraries "")
  foreach(lib rosbag_storage rostime roscpp_serialization cpp_common console_bridge)
    find_library(VIKD_ROS1_LIB_${lib} ${lib})
    mark_as_advanced(VIKD_ROS1_LIB_${lib})
    if(VIKD_ROS1_LIB_${lib})
      list(APPEND libraries ${VIKD_ROS1_LIB_${lib}})
    else()
      list(APPEND missing "lib${lib}")
    endif()
  endforeach()
  if(missing)
    list(JOIN missing ", " text)
    set(VIKD_HAVE_ROS1 FALSE PARENT_SCOPE)
    set(VIKD_ROS1_MISSING "${text}" PARENT_SCOPE)
    return()
  endif()
  list(REMOVE_DUPLICATES include_dirs)
  list(REMOVE_ITEM include_dirs /usr/include)
  if(NOT TARGET vikd_ros1)
    add_library(vikd_ros1 INTERFACE IMPORTED)
    # SYSTEM: the ROS headers are not -Wextra clean, and -Werror must not see them.
    set_target_properties(vikd_ros1 PROPERTIES
      INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${include_dirs}"
      INTERFACE_INCLUDE_DIRECTORIES "${include_dirs}"
      INTERFACE_LINK_LIBRARIES "${libraries}")
  endif()
  set(VIKD_HAVE_ROS1 TRUE PARENT_SCOPE)
endfunction()
