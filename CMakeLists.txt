cmake_minimum_required(VERSION 3.16)
# C and C++ are for the generated interface libraries; the executables are Rust.
project(hopper_actuator C CXX)

if(NOT CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
endif()

option(HOPPER_BUILD_RUST
  "Build the Rust executables (hopper_node, hopper_sim) with cargo and install them" ON)
set(HOPPER_CARGO_TARGET_DIR "${CMAKE_CURRENT_SOURCE_DIR}/target" CACHE PATH
  "CARGO_TARGET_DIR for the Rust build (default: the repository's own target/)")
set(HOPPER_CARGO_ARGS "" CACHE STRING
  "Extra arguments for 'cargo build --release --bins' (a CMake list, e.g. --locked)")

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
# action/*.action: the generated SendGoal/GetResult/FeedbackMessage types use these.
find_package(action_msgs REQUIRED)
find_package(unique_identifier_msgs REQUIRED)

# ---------------------------------------------------------------- interfaces
file(GLOB hopper_msg_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/msg/*.msg")
file(GLOB hopper_srv_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/srv/*.srv")
file(GLOB hopper_action_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/action/*.action")
set(hopper_interface_files ${hopper_msg_files} ${hopper_srv_files} ${hopper_action_files})
list(SORT hopper_interface_files)
if(NOT hopper_interface_files)
  message(FATAL_ERROR "no interface files found in msg/, srv/ or action/")
endif()

rosidl_generate_interfaces(${PROJECT_NAME}
  ${hopper_interface_files}
  DEPENDENCIES std_msgs action_msgs unique_identifier_msgs
)
ament_export_dependencies(rosidl_default_runtime)

# The generated Python package (hopper_actuator.msg, .srv, .action) has the name of the
# Python package in python/ (pip install ./python): its __init__.py, written empty by
# rosidl_generator_py, becomes one that lets both be imported, in either order on sys.path.
set(_hopper_py_init "${CMAKE_CURRENT_BINARY_DIR}/rosidl_generator_py/${PROJECT_NAME}/__init__.py")
if(EXISTS "${_hopper_py_init}")
  configure_file("${CMAKE_CURRENT_SOURCE_DIR}/python/ros_package_init.py" "${_hopper_py_init}" COPYONLY)
endif()

# rosidl_generator_py adds the interpreter's Python and NumPy include directories to
# the PUBLIC include directories of <pkg>__rosidl_generator_py. With the pip-installed
# ROS 2 of launch_scripts/setup_ros_env.sh the interpreter is the repository's own
# .venv, i.e. inside this source tree, and install(EXPORT) then stops with "...
# INTERFACE_INCLUDE_DIRECTORIES property contains path ... which is prefixed in the
# source directory". Such paths are only meaningful on this machine anyway, so keep
# them for the build and leave them out of the installed export.
set(_hopper_py_target "${PROJECT_NAME}__rosidl_generator_py")
if(TARGET ${_hopper_py_target})
  get_target_property(_hopper_py_incs ${_hopper_py_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_hopper_py_incs)
    set(_hopper_py_fixed "")
    foreach(_inc IN LISTS _hopper_py_incs)
      string(FIND "${_inc}/" "${CMAKE_CURRENT_SOURCE_DIR}/" _in_src)
      string(FIND "${_inc}/" "${CMAKE_CURRENT_BINARY_DIR}/" _in_bin)
      if(_in_src EQUAL 0 OR _in_bin EQUAL 0)
        list(APPEND _hopper_py_fixed "$<BUILD_INTERFACE:${_inc}>")
      else()
        list(APPEND _hopper_py_fixed "${_inc}")
      endif()
    endforeach()
    set_target_properties(${_hopper_py_target} PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${_hopper_py_fixed}")
  endif()
endif()

# ---------------------------------------------------------------- Rust executables
set(hopper_rust_bins hopper_node hopper_sim)
if(HOPPER_BUILD_RUST)
  find_program(CARGO_EXECUTABLE cargo
    HINTS "$ENV{CARGO_HOME}/bin" "$ENV{HOME}/.cargo/bin")
  if(NOT CARGO_EXECUTABLE)
    message(FATAL_ERROR
      "HOPPER_BUILD_RUST is ON but cargo was not found; install Rust (rustup) "
      "or configure with -DHOPPER_BUILD_RUST=OFF")
  endif()
  message(STATUS "hopper_actuator: Rust build with ${CARGO_EXECUTABLE}, "
    "CARGO_TARGET_DIR=${HOPPER_CARGO_TARGET_DIR}")

  set(hopper_rust_outputs "")
  foreach(bin IN LISTS hopper_rust_bins)
    list(APPEND hopper_rust_outputs "${HOPPER_CARGO_TARGET_DIR}/release/${bin}")
  endforeach()

  # Always run: cargo itself decides what is out of date.
  add_custom_target(hopper_rust ALL
    COMMAND "${CMAKE_COMMAND}" -E env "CARGO_TARGET_DIR=${HOPPER_CARGO_TARGET_DIR}"
            "${CARGO_EXECUTABLE}" build --release --bins ${HOPPER_CARGO_ARGS}
    WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
    COMMENT "cargo build --release --bins (CARGO_TARGET_DIR=${HOPPER_CARGO_TARGET_DIR})"
    USES_TERMINAL
    VERBATIM
  )

  # `ros2 run hopper_actuator hopper_node` looks in lib/<package>/.
  install(PROGRAMS ${hopper_rust_outputs} DESTINATION "lib/${PROJECT_NAME}")
else()
  message(STATUS "hopper_actuator: HOPPER_BUILD_RUST=OFF, "
    "building the interfaces only (no hopper_node/hopper_sim installed)")
endif()

# ---------------------------------------------------------------- data
foreach(dir IN ITEMS params launch_scripts urdf)
  # An empty directory does not survive a git clone; install what exists.
  if(IS_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/${dir}")
    install(DIRECTORY "${dir}/"
      DESTINATION "share/${PROJECT_NAME}/${dir}"
      USE_SOURCE_PERMISSIONS
      PATTERN "__pycache__" EXCLUDE
      PATTERN "*.pyc" EXCLUDE)
  endif()
endforeach()

ament_package()
