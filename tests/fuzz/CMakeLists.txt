# libFuzzer targets, one per reader (tests/fuzz/README.md). Built with
# -DRTW_FUZZ=ON and clang; run with scripts/fuzz.sh. Each target also runs
# once over its seed corpus as a CTest test (label `fuzz`): the committed
# seeds of tests/fuzz/corpus/<target>/ and the generated ones, so a crash
# input added to the committed corpus stays a regression test.
set(RTW_FUZZ_TARGETS
  rtwin_trial=rtw_replay
  jigsaws=rtw_replay
  dlfd=rtw_replay
  joints_csv=rtw_replay
  geometry_json=rtw_core
  placement_json=rtw_replay
  recording=rtw_calibration
  tissue_curve=rtw_calibration
  shard_report=rtw_replay
  teleop_model=rtw_teleop
  teleop_gains=rtw_experiments
  teleop_packet=rtw_teleop
  perturbation=rtw_calibration)
foreach(entry ${RTW_FUZZ_TARGETS})
  string(REPLACE "=" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 lib)
  add_executable(fuzz_${name} ${name}_fuzz.cc)
  target_link_libraries(fuzz_${name} PRIVATE ${lib} rtw_warnings)
  target_include_directories(fuzz_${name} PRIVATE "${PROJECT_SOURCE_DIR}")
  target_compile_definitions(fuzz_${name} PRIVATE RTW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/fuzz")
  if(RTW_BUILD_TESTS)
    add_test(NAME fuzz.${name}
             COMMAND "${PROJECT_SOURCE_DIR}/scripts/fuzz.sh" --corpus-only --build "${PROJECT_BINARY_DIR}" ${name})
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  endif()
endforeach()
