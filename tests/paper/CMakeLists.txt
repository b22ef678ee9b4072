# scripts/paper_results, the paper study's results pipeline (issue 12): on the synthetic paper
# study of segwave_synthetic_db --paper (every output, every comparison number against what the
# study was built to contain, regeneration byte for byte, refusals), and on a tiny real study
# given by its sweep file. Skipped (77) when /usr/bin/python3 lacks numpy, matplotlib or h5py.
add_test(NAME paper.PipelineReproducesWhatTheSyntheticStudyWasBuiltToContain
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_paper_results.py $<TARGET_FILE:segwave_synthetic_db>
          $<TARGET_FILE:study> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/synthetic)
add_test(NAME paper.PipelineRunsOnATinyRealStudyGivenByItsSweepFile
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_paper_results.py $<TARGET_FILE:segwave_synthetic_db>
          $<TARGET_FILE:study> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/tiny --tiny)
set_tests_properties(paper.PipelineReproducesWhatTheSyntheticStudyWasBuiltToContain
                     paper.PipelineRunsOnATinyRealStudyGivenByItsSweepFile
                     PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 ENVIRONMENT "MPLBACKEND=Agg")
# scripts/ring_profile.py (the direction of a radial segregation, docs/results.md): spheres placed
# by hand, their rings' counts and shares known exactly; the slab limits; the refusals.
add_test(NAME paper.RingProfileCountsEachRingsSpheresByTheirCentres
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_ring_profile.py ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/ring-profile)
set_tests_properties(paper.RingProfileCountsEachRingsSpheresByTheirCentres PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
