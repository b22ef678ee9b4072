add_executable(segwave_db_tests
  test_analysis.cpp
  test_database.cpp
  test_format.cpp
)
target_link_libraries(segwave_db_tests PRIVATE segwave_db GTest::gtest_main)
gtest_discover_tests(segwave_db_tests DISCOVERY_TIMEOUT 60)

# The rest are tests of the Python scripts: not part of the sanitizer build.
if(SEGWAVE_SANITIZE)
  return()
endif()

# A small synthetic results database (three or more ratios, replicas, a travelling wave) for
# the plot scripts and for looking at their output.
add_executable(segwave_synthetic_db make_synthetic_db.cpp)
target_link_libraries(segwave_synthetic_db PRIVATE segwave_db)

# The three plot scripts on that database; skipped (77) when /usr/bin/python3 lacks matplotlib.
add_test(NAME db.plot_scripts_smoke
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/plot_smoke.sh $<TARGET_FILE:segwave_synthetic_db>
          ${CMAKE_SOURCE_DIR}/scripts ${CMAKE_CURRENT_BINARY_DIR}/plot_smoke)
set_tests_properties(db.plot_scripts_smoke PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# Two synthetic databases (a reference and three settings) for the speed-accuracy scripts.
add_executable(segwave_synthetic_accuracy_db make_synthetic_accuracy_db.cpp)
target_link_libraries(segwave_synthetic_accuracy_db PRIVATE segwave_db)
add_test(NAME db.speed_accuracy_smoke
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/speed_accuracy_smoke.sh $<TARGET_FILE:segwave_synthetic_accuracy_db>
          ${CMAKE_SOURCE_DIR}/scripts ${CMAKE_CURRENT_BINARY_DIR}/speed_accuracy_smoke)
set_tests_properties(db.speed_accuracy_smoke PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
