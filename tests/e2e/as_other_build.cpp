// as_other_build IN OUT: rewrites checkpoint IN as OUT as if another build of segwave had written
// it (another git commit and build flags; the state, the run's cost and the host unchanged), for
// the tests of the resume check and of provenance. This program defines the engine's version
// functions itself, so the linker never takes engine/version.cpp out of the engine library.
#include <cstdio>
#include <exception>

#include "checkpoint.h"
#include "version.h"

namespace segwave {
const char* engine_version() { return "0.1.0"; }
const char* engine_git_commit() { return "0123456789ab-other"; }
const char* engine_build_flags() { return "Release -O0 -DOTHER_BUILD"; }
}  // namespace segwave

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: as_other_build IN OUT\n");
    return 2;
  }
  try {
    segwave::CheckpointInfo info;
    const segwave::SimulationState state = segwave::read_checkpoint(argv[1], std::nullopt, &info);
    segwave::write_checkpoint(argv[2], state, info.cost);  // the run's cost and writer host kept
  } catch (const std::exception& e) {
    std::fprintf(stderr, "as_other_build: %s\n", e.what());
    return 1;
  }
  return 0;
}
