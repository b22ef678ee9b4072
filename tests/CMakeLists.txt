include(GoogleTest)
add_executable(segwave_tests
  unit/test_params.cpp
)
target_link_libraries(segwave_tests PRIVATE segwave_engine segwave_study GTest::gtest_main)
gtest_discover_tests(segwave_tests DISCOVERY_TIMEOUT 60)
