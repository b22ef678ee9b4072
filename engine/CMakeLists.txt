add_library(segwave_engine
  checkpoint.cpp
  snapshot.cpp
  shared_fs.cpp
  params.cpp
  param_table.cpp
  state.cpp
  neighbor.cpp
  simulation.cpp
  pair_kernel_sse2.cpp
  pair_kernel_avx2.cpp
  scene.cpp
  lammps_data.cpp
  observables.cpp
  observations.cpp
  stability_probe.cpp
  version.cpp
)
target_include_directories(segwave_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${SEGWAVE_GENERATED})
target_link_libraries(segwave_engine PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)
# HDF5 stays inside checkpoint.cpp and snapshot.cpp (and their internal hdf5_support.h): linked privately, its headers not exported.
target_link_libraries(segwave_engine PRIVATE hdf5::hdf5)
add_dependencies(segwave_engine segwave_version)
# Only the AVX2 pair kernel is compiled for AVX2 (no FMA, so its lanes round as the scalar law);
# it runs only where the CPU has AVX2 (engine/pair_kernel.h).
set_source_files_properties(pair_kernel_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mno-fma")
