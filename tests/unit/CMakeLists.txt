add_executable(segwave_unit_tests
  test_contact_law.cpp
  test_neighbor.cpp
  test_observables.cpp
  test_measures.cpp
  test_registry.cpp
  test_params.cpp
  test_sweep.cpp
  test_progress.cpp
  test_shared_fs.cpp
  test_run_dir.cpp
  test_job.cpp
)
target_link_libraries(segwave_unit_tests PRIVATE segwave_engine segwave_study GTest::gtest_main)
gtest_discover_tests(segwave_unit_tests DISCOVERY_TIMEOUT 60)
