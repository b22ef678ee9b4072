# The hostile-file corpus (issue 14): every reader (checkpoint, snapshot, results database, sweep
# file, params.txt, progress.txt) against damaged and malformed files generated in the test:
# wrong types and shapes, huge dimensions, truncation at many offsets, seeded random bit flips.
# Also built and run under AddressSanitizer and UndefinedBehaviorSanitizer (scripts/test).
add_executable(segwave_hostile_tests
  test_hostile_checkpoint.cpp
  test_hostile_snapshot.cpp
  test_hostile_database.cpp
  test_hostile_text.cpp
)
target_include_directories(segwave_hostile_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../db)
target_link_libraries(segwave_hostile_tests PRIVATE segwave_engine segwave_db segwave_study hdf5::hdf5
                      SQLite::SQLite3 GTest::gtest_main)
gtest_discover_tests(segwave_hostile_tests DISCOVERY_TIMEOUT 60)
