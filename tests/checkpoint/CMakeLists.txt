add_executable(segwave_checkpoint_tests
  test_checkpoint.cpp
  test_checkpoint_store.cpp
  test_checkpoint_cost.cpp
)
target_link_libraries(segwave_checkpoint_tests PRIVATE segwave_engine GTest::gtest_main)
gtest_discover_tests(segwave_checkpoint_tests DISCOVERY_TIMEOUT 60)
