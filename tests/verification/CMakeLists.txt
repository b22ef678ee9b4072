add_executable(segwave_verification_tests
  verification_helpers.cpp
  test_normal_impact.cpp
  test_oblique_impact.cpp
  test_rolling.cpp
  test_conservation.cpp
  test_stability.cpp
  test_blowup_guards.cpp
  test_wall_history.cpp
  test_predictor.cpp
  test_model_terms.cpp
  test_force_check.cpp
  test_stability_map.cpp
)
target_link_libraries(segwave_verification_tests PRIVATE segwave_engine GTest::gtest_main)
gtest_discover_tests(segwave_verification_tests DISCOVERY_TIMEOUT 60)
