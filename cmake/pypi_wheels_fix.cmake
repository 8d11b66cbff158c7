# Injected with -DCMAKE_PROJECT_INCLUDE=<this file> when building rotor_dynamics_msgs against the
# ROS 2 Jazzy wheels from PyPI (see README.md). Not needed, and not used, in a regular Jazzy workspace.
#
# Why: the wheels' exported `<pkg>__rosidl_generator_py` imported targets carry the include
# directories of the machine that built them (/opt/python/cp311-cp311/...). CMake refuses to generate
# when an imported target names a non-existent include directory. Those targets only need this
# interpreter's Python headers and numpy's headers, so once every find_package() has run we reset
# them. Deferring to the end of the top-level directory keeps the package's CMakeLists.txt standard.
cmake_minimum_required(VERSION 3.21)  # IMPORTED_TARGETS directory property

function(_rdr_fix_generator_py_includes)
  if(NOT Python3_EXECUTABLE)
    find_package(Python3 REQUIRED COMPONENTS Interpreter)
  endif()
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
      "import sysconfig, numpy; print(sysconfig.get_paths()['include'] + ';' + numpy.get_include(), end='')"
    OUTPUT_VARIABLE _rdr_includes
    RESULT_VARIABLE _rdr_rc)
  if(NOT _rdr_rc EQUAL 0)
    message(FATAL_ERROR "pypi_wheels_fix.cmake: cannot query the Python/numpy include directories "
      "from ${Python3_EXECUTABLE}")
  endif()
  get_directory_property(_rdr_targets DIRECTORY "${CMAKE_SOURCE_DIR}" IMPORTED_TARGETS)
  set(_rdr_fixed "")
  foreach(_t IN LISTS _rdr_targets)
    if(_t MATCHES "__rosidl_generator_py$")
      get_target_property(_inc "${_t}" INTERFACE_INCLUDE_DIRECTORIES)
      if(_inc MATCHES "^/opt/python/" OR _inc MATCHES ";/opt/python/")
        set_target_properties("${_t}" PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_rdr_includes}")
        list(APPEND _rdr_fixed "${_t}")
      endif()
    endif()
  endforeach()
  list(LENGTH _rdr_fixed _n)
  message(STATUS "pypi_wheels_fix: reset include directories of ${_n} imported rosidl_generator_py targets")
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _rdr_fix_generator_py_includes)
