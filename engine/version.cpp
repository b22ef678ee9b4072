#include "version.h"

#include "segwave_version.h"

namespace segwave {
const char* engine_version() { return SEGWAVE_VERSION; }
const char* engine_git_commit() { return SEGWAVE_GIT_COMMIT; }
const char* engine_build_flags() { return SEGWAVE_BUILD_FLAGS; }
}  // namespace segwave
