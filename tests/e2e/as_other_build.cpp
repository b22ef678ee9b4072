// as_other_build IN OUT: rewrites checkpoint IN as OUT as if another build of segwave had written
// it (another git commit and build flags; the state itself unchanged), for the tests of the
// resume check. This program defines the engine's version functions itself, so the linker
// never takes engine/version.cpp out of the engine library.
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
    segwave::write_checkpoint(argv[2], segwave::read_checkpoint(argv[1]));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "as_other_build: %s\n", e.what());
    return 1;
  }
  return 0;
}
