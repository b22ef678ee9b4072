#include "records.h"

#include <stdexcept>

namespace segwave::db {

const char* run_status_name(RunStatus status) {
  switch (status) {
    case RunStatus::pending: return "pending";
    case RunStatus::running: return "running";
    case RunStatus::done: return "done";
    case RunStatus::failed: return "failed";
    case RunStatus::interrupted: return "interrupted";
  }
  return "?";
}

RunStatus run_status_from_name(const std::string& name) {
  for (const RunStatus s :
       {RunStatus::pending, RunStatus::running, RunStatus::done, RunStatus::failed, RunStatus::interrupted})
    if (name == run_status_name(s)) return s;
  throw std::invalid_argument("unknown run status '" + name + "' (allowed: pending, running, done, failed, interrupted)");
}

}  // namespace segwave::db
