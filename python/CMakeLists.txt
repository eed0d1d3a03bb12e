# The Python package `rtwin` (docs/python.md): a nanobind extension
# rtwin._rtwin over the rtw libraries of this build (no second build of them),
# plus the pure-Python modules of python/rtwin/, laid out as an importable
# package in build/python/. scripts/build.sh puts that folder on the .venv's
# path (a .pth file), so `import rtwin` works in the project's Python.

# Inside pip (scikit-build-core sets SKBUILD and Python_EXECUTABLE): the
# interpreter that builds the wheel.
if(SKBUILD AND DEFINED Python_EXECUTABLE)
  set(_rtw_default_python "${Python_EXECUTABLE}")
else()
  set(_rtw_default_python "${PROJECT_SOURCE_DIR}/.venv/bin/python")
endif()
set(RTW_PYTHON_EXECUTABLE "${_rtw_default_python}" CACHE FILEPATH
    "Python interpreter the bindings are built for (the project's .venv)")
set(Python_EXECUTABLE "${RTW_PYTHON_EXECUTABLE}")
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_VARIABLE _rtw_nanobind_dir OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE _rtw_nanobind_rc ERROR_QUIET)
if(NOT _rtw_nanobind_rc EQUAL 0)
  message(FATAL_ERROR "nanobind not found for ${Python_EXECUTABLE}: run scripts/install_deps.sh "
                      "(or configure with -DRTW_BUILD_PYTHON=OFF)")
endif()
find_package(nanobind CONFIG REQUIRED HINTS "${_rtw_nanobind_dir}")

# The extension links the static rtw libraries into a shared module. NOMINSIZE:
# the binding code is built with the project's -O flags, not nanobind's -Os (the
# per-pose loop of ik runs in it).
set_target_properties(rtw_base rtw_core rtw_twin rtw_replay rtw_calibration rtw_control rtw_teleop
                      rtw_haptics rtw_experiments rtw_media PROPERTIES
                      POSITION_INDEPENDENT_CODE ON)

set(RTW_PYTHON_PACKAGE_DIR "${CMAKE_CURRENT_BINARY_DIR}/rtwin")
nanobind_add_module(_rtwin NB_STATIC NOMINSIZE
  src/module.cc
  src/kinematics_bindings.cc
  src/replay_bindings.cc
  src/twin_bindings.cc
  src/calibration_bindings.cc
  src/teleop_bindings.cc
  src/teleop_trial_bindings.cc
  src/teleop_serve_bindings.cc
  src/haptics_bindings.cc
  src/media_bindings.cc
  src/indentation_bindings.cc
  src/provenance_bindings.cc)
target_link_libraries(_rtwin PRIVATE rtw::core rtw::twin rtw::replay rtw::calibration rtw::teleop
                      rtw::haptics rtw::experiments rtw::media fmt::fmt)
target_include_directories(_rtwin PRIVATE "${PROJECT_SOURCE_DIR}")
set_target_properties(_rtwin PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY "${RTW_PYTHON_PACKAGE_DIR}"
  BUILD_RPATH "${MuJoCo_LIBRARY_DIR}")

# The pure-Python part, copied next to the extension.
file(GLOB _rtw_py_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/rtwin/*.py"
     "${CMAKE_CURRENT_SOURCE_DIR}/rtwin/py.typed")
set(_rtw_py_outputs)
foreach(_src IN LISTS _rtw_py_sources)
  get_filename_component(_name "${_src}" NAME)
  set(_dst "${RTW_PYTHON_PACKAGE_DIR}/${_name}")
  add_custom_command(OUTPUT "${_dst}" COMMAND ${CMAKE_COMMAND} -E copy "${_src}" "${_dst}"
                     DEPENDS "${_src}" VERBATIM)
  list(APPEND _rtw_py_outputs "${_dst}")
endforeach()
add_custom_target(rtwin_python_files ALL DEPENDS ${_rtw_py_outputs})

# Type stubs of the extension (imports it once at build time).
nanobind_add_stub(_rtwin_stub
  MODULE rtwin._rtwin
  OUTPUT "${RTW_PYTHON_PACKAGE_DIR}/_rtwin.pyi"
  PYTHON_PATH "${CMAKE_CURRENT_BINARY_DIR}"
  DEPENDS _rtwin rtwin_python_files)

# Everything a Python user needs: `cmake --build build --target rtwin_python`.
add_custom_target(rtwin_python ALL DEPENDS _rtwin _rtwin_stub rtwin_python_files)

# Inside pip: the wheel's install rules (the module, the executable, the resources).
if(SKBUILD)
  include(rtw_wheel)
endif()
