# The Slurm executor against a real single-node cluster (slurm_cluster.h). One process runs every
# case, so that the cluster starts once (about 5 s) instead of once per case; it never skips.
add_executable(segwave_slurm_tests
  slurm_cluster.cpp
  test_slurm.cpp
  ../e2e/process.cpp
  ../e2e/study_helpers.cpp
)
target_include_directories(segwave_slurm_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../e2e)
target_link_libraries(segwave_slurm_tests PRIVATE segwave_engine segwave_study GTest::gtest_main)
target_compile_definitions(segwave_slurm_tests PRIVATE
  SEGWAVE_STUDY_BINARY="$<TARGET_FILE:study>"
  SEGWAVE_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  SEGWAVE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(segwave_slurm_tests study)
add_test(NAME Slurm.RealSingleNodeCluster COMMAND segwave_slurm_tests)
set_tests_properties(Slurm.RealSingleNodeCluster PROPERTIES TIMEOUT 900)
