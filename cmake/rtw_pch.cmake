# Precompiled third-party headers for the tests and benchmarks (RTW_PCH, on by
# default).
#
# A test file spends about 4.6 s of its compile on GoogleTest, Eigen,
# nlohmann/json, fmt and MuJoCo's headers before any of its own code (GCC 12,
# -O3, on the 2-core build machine; 1.5 s with this header): the test
# executables (one per folder, tests/CMakeLists.txt) share one precompiled
# header of them, as the benchmarks share another. The libraries do not use
# one: measured per file, a precompiled header saved 2-4 s on the Eigen-heavy
# sources and cost up to 6 s on the light ones (loading it), about even over a
# library plus the 8-10 s of building it; they are unity builds instead
# (RTW_UNITY in CMakeLists.txt).
#
# The headers are force-included, so a test that forgets an include of one of
# them still compiles with RTW_PCH=ON: configure with -DRTW_PCH=OFF to check
# include hygiene. Off by default in the sanitizer build (clang), which has not
# been timed with it.
if(RTW_SANITIZE)
  set(_rtw_pch_default OFF)
else()
  set(_rtw_pch_default ON)
endif()
option(RTW_PCH "Precompile the third-party headers of each target" ${_rtw_pch_default})

# ccache caches a compile that uses a precompiled header only with this
# sloppiness (ccache manual, "Precompiled headers"); without it every such
# compile is a cache miss, never a wrong hit. Targets copy the launcher when
# they are created, so this applies to all of rtwin's targets.
if(RTW_PCH AND CMAKE_CXX_COMPILER_LAUNCHER MATCHES "ccache$")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CMAKE_COMMAND}" -E env
      CCACHE_SLOPPINESS=pch_defines,time_macros ${CMAKE_CXX_COMPILER_LAUNCHER})
endif()

# rtw_precompile(<target> <header>...): precompile <header>... (system headers
# as <name>) for <target>'s own sources.
function(rtw_precompile target)
  if(RTW_PCH)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()

# rtw_precompile_shared(<target> <owner>): <target> uses <owner>'s precompiled
# header; both must be compiled with the same options and definitions (GCC
# rejects the header otherwise, and the compile falls back to parsing).
function(rtw_precompile_shared target owner)
  if(RTW_PCH)
    target_precompile_headers(${target} REUSE_FROM ${owner})
  endif()
endfunction()
