add_executable(segwave_regression_tests
  test_determinism.cpp
  test_scene.cpp
  test_observation_determinism.cpp
  test_reference_hash.cpp
)
target_link_libraries(segwave_regression_tests PRIVATE segwave_engine GTest::gtest_main)
gtest_discover_tests(segwave_regression_tests DISCOVERY_TIMEOUT 60)
