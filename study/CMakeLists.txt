add_library(segwave_study
  presets.cpp
  cli_util.cpp
  cmd_drum.cpp
  cmd_bench.cpp
  cmd_stability.cpp
  cmd_worker.cpp
  worker.cpp
  run_loop.cpp
  progress.cpp
  sweep.cpp
  run_dir.cpp
  catalogue.cpp
  manager.cpp
  job.cpp
  local_executor.cpp
  slurm_executor.cpp
  study_lock.cpp
  plan.cpp
  export.cpp
  cmd_study.cpp
  cmd_observe.cpp
)
target_include_directories(segwave_study PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(segwave_study PUBLIC segwave_engine segwave_db Boost::program_options PRIVATE tomlplusplus::tomlplusplus)

add_executable(study main.cpp)
target_link_libraries(study PRIVATE segwave_study)
