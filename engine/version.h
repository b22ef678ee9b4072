// Engine version, the git commit it was built from, and the build flags.
#pragma once

namespace segwave {
const char* engine_version();
const char* engine_git_commit();
const char* engine_build_flags();
}  // namespace segwave
