add_executable(segwave_checkpoint_tests
  test_checkpoint.cpp
  test_checkpoint_store.cpp
  test_checkpoint_cost.cpp
  test_snapshot.cpp
)
target_link_libraries(segwave_checkpoint_tests PRIVATE segwave_engine GTest::gtest_main)
gtest_discover_tests(segwave_checkpoint_tests DISCOVERY_TIMEOUT 60)

# scripts/plot_cross_sections.py on a tiny generated run directory; skipped (77) when
# /usr/bin/python3 lacks h5py, numpy or matplotlib. A test of the Python script: not part of
# the sanitizer build.
if(SEGWAVE_SANITIZE)
  return()
endif()
add_executable(make_snapshot_run make_snapshot_run.cpp)
target_link_libraries(make_snapshot_run PRIVATE segwave_engine)
add_test(NAME PlotCrossSections.SmokeTest
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/plot_smoke.sh $<TARGET_FILE:make_snapshot_run>
    ${PROJECT_SOURCE_DIR}/scripts/plot_cross_sections.py ${CMAKE_CURRENT_BINARY_DIR}/plot-smoke /usr/bin/python3)
set_tests_properties(PlotCrossSections.SmokeTest PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
