# FindMuJoCo
# ----------
# Finds the MuJoCo C library and headers shipped in the official `mujoco` wheel
# (package `mujoco-core` on PyPI installs them under site-packages/mujoco/).
#
# Search order:
#   1. MUJOCO_DIR (CMake variable or environment variable): a folder holding
#      include/mujoco/mujoco.h and libmujoco.so* (or lib/libmujoco.so*).
#   2. The project-local virtual environment ${PROJECT_SOURCE_DIR}/.venv.
#   3. The `mujoco` package of Python_EXECUTABLE when that is set (a build
#      inside pip: scikit-build-core passes the interpreter that builds).
#
# Defines the imported target mujoco::mujoco and the variables MuJoCo_FOUND,
# MuJoCo_INCLUDE_DIR, MuJoCo_LIBRARY, MuJoCo_VERSION.

set(_mujoco_hints)
if(DEFINED MUJOCO_DIR)
  list(APPEND _mujoco_hints "${MUJOCO_DIR}")
elseif(DEFINED ENV{MUJOCO_DIR})
  list(APPEND _mujoco_hints "$ENV{MUJOCO_DIR}")
endif()
file(GLOB _mujoco_venv_dirs
     "${PROJECT_SOURCE_DIR}/.venv/lib/python3*/site-packages/mujoco")
list(APPEND _mujoco_hints ${_mujoco_venv_dirs})
if(DEFINED Python_EXECUTABLE)
  execute_process(COMMAND "${Python_EXECUTABLE}" -c
                  "import importlib.util, os; print(os.path.dirname(importlib.util.find_spec('mujoco').origin))"
                  OUTPUT_VARIABLE _mujoco_python_dir OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE _mujoco_python_rc ERROR_QUIET)
  if(_mujoco_python_rc EQUAL 0 AND IS_DIRECTORY "${_mujoco_python_dir}")
    list(APPEND _mujoco_hints "${_mujoco_python_dir}")
  endif()
endif()

find_path(MuJoCo_INCLUDE_DIR mujoco/mujoco.h
          HINTS ${_mujoco_hints} PATH_SUFFIXES include NO_DEFAULT_PATH)

# The wheel ships only the versioned file libmujoco.so.X.Y.Z (no symlink).
set(MuJoCo_LIBRARY "")
foreach(_dir IN LISTS _mujoco_hints)
  file(GLOB _libs "${_dir}/libmujoco.so*" "${_dir}/lib/libmujoco.so*")
  if(_libs)
    list(SORT _libs)
    list(GET _libs -1 MuJoCo_LIBRARY)
    break()
  endif()
endforeach()

if(MuJoCo_INCLUDE_DIR AND EXISTS "${MuJoCo_INCLUDE_DIR}/mujoco/mujoco.h")
  file(STRINGS "${MuJoCo_INCLUDE_DIR}/mujoco/mujoco.h" _ver
       REGEX "^#define mjVERSION_HEADER [0-9]+")
  string(REGEX MATCH "[0-9]+" MuJoCo_VERSION_NUMBER "${_ver}")
endif()
if(MuJoCo_LIBRARY MATCHES "libmujoco\\.so\\.([0-9.]+)$")
  set(MuJoCo_VERSION "${CMAKE_MATCH_1}")
endif()

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(MuJoCo
  REQUIRED_VARS MuJoCo_LIBRARY MuJoCo_INCLUDE_DIR
  VERSION_VAR MuJoCo_VERSION
  FAIL_MESSAGE "MuJoCo not found: run scripts/install_deps.sh (installs the pinned wheel into .venv/) or set MUJOCO_DIR")

if(MuJoCo_FOUND AND NOT TARGET mujoco::mujoco)
  add_library(mujoco::mujoco SHARED IMPORTED)
  get_filename_component(_soname "${MuJoCo_LIBRARY}" NAME)
  set_target_properties(mujoco::mujoco PROPERTIES
    IMPORTED_LOCATION "${MuJoCo_LIBRARY}"
    IMPORTED_SONAME "${_soname}"
    INTERFACE_INCLUDE_DIRECTORIES "${MuJoCo_INCLUDE_DIR}")
  get_filename_component(MuJoCo_LIBRARY_DIR "${MuJoCo_LIBRARY}" DIRECTORY)
endif()
mark_as_advanced(MuJoCo_INCLUDE_DIR MuJoCo_LIBRARY)
