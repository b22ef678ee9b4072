add_executable(segwave_e2e_tests
  process.cpp
  study_helpers.cpp
  test_worker_restart.cpp
  test_study.cpp
  test_manager_process.cpp
  test_study_runner.cpp
  test_bench.cpp
  test_observe.cpp
  test_unstable_run.cpp
)
target_link_libraries(segwave_e2e_tests PRIVATE segwave_engine segwave_db segwave_study SQLite::SQLite3 GTest::gtest_main)
target_compile_definitions(segwave_e2e_tests PRIVATE
  SEGWAVE_STUDY_BINARY="$<TARGET_FILE:study>"
  SEGWAVE_AS_OTHER_BUILD="$<TARGET_FILE:as_other_build>"
  SEGWAVE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  SEGWAVE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(segwave_e2e_tests study as_other_build)
gtest_discover_tests(segwave_e2e_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)

add_executable(as_other_build as_other_build.cpp)
target_link_libraries(as_other_build PRIVATE segwave_engine)
