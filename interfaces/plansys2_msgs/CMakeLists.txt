# The plansys2_msgs messages that oeg_ros's plansys2_bridge follows, with
# PlanSys2's own package and type names and field lists, so that they are the
# same types on the wire as a real PlanSys2's. ./dev builds this into .venv;
# COLCON_IGNORE keeps it out of a colcon workspace, where PlanSys2's own
# plansys2_msgs is the one to use (README, "Running beside PlanSys2").
cmake_minimum_required(VERSION 3.8)
project(plansys2_msgs)

find_package(ament_cmake REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)

# The pip wheels of ROS export the Python include directories of the machine
# that built them (/opt/python/...): point those at this Python's instead.
get_directory_property(_imported IMPORTED_TARGETS)
foreach(_target IN LISTS _imported)
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT _dirs)
    continue()
  endif()
  set(_kept)
  set(_dropped FALSE)
  foreach(_dir IN LISTS _dirs)
    if(IS_ABSOLUTE "${_dir}" AND NOT EXISTS "${_dir}")
      set(_dropped TRUE)
    else()
      list(APPEND _kept "${_dir}")
    endif()
  endforeach()
  if(_dropped)
    list(APPEND _kept ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/PlanItem.msg"
  "msg/Plan.msg"
  "msg/ActionExecutionInfo.msg"
  "msg/ExecutionEvent.msg"
  DEPENDENCIES builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
