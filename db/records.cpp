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

const PlateauStats& SummaryRow::plateau_of(std::string_view name) const {
  const std::vector<std::size_t>& list = plateau_observables();
  for (std::size_t k = 0; k < list.size() && k < plateau.size(); ++k)
    if (kObservables[list[k]].plateau == name) return plateau[k];
  throw std::out_of_range("summary: no plateau observable named " + std::string(name));
}

}  // namespace segwave::db
