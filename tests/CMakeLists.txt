include(GoogleTest)
# One GoogleTest executable per folder; each folder's CMakeLists.txt lists its sources.
add_subdirectory(unit)
add_subdirectory(verification)
add_subdirectory(regression)
add_subdirectory(checkpoint)
add_subdirectory(e2e)
add_subdirectory(db)
add_subdirectory(slurm)
