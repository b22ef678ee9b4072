include(GoogleTest)
# One GoogleTest executable per folder; each folder's CMakeLists.txt lists its sources.
# The sanitizer build (SEGWAVE_SANITIZE, scripts/test) has the in-process suites only: the
# end-to-end, Slurm and paper-pipeline tests start `study` processes that run real drums for
# minutes, which under the sanitizers' 2-5x would push the CI run past its budget; the plain
# build runs them, and the code they reach in-process (readers, database, catalogue, reindex) runs
# under the sanitizers in the suites below.
include_directories(${CMAKE_CURRENT_SOURCE_DIR}/common)  # test_support.h
add_subdirectory(unit)
add_subdirectory(verification)
add_subdirectory(regression)
add_subdirectory(checkpoint)
add_subdirectory(hostile)
add_subdirectory(db)
if(NOT SEGWAVE_SANITIZE)
  add_subdirectory(e2e)
  add_subdirectory(slurm)
  add_subdirectory(paper)
endif()
