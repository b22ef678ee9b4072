// Sub-commands of the `study` executable. Each takes the arguments after its name and
// returns the process exit code; bad usage throws UsageError (exit 2).
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace segwave {

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

int cmd_drum(const std::vector<std::string>& args);
int cmd_bench(const std::vector<std::string>& args);
int cmd_worker(const std::vector<std::string>& args);
int cmd_run(const std::vector<std::string>& args);
int cmd_status(const std::vector<std::string>& args);
int cmd_query(const std::vector<std::string>& args);
int cmd_reindex(const std::vector<std::string>& args);
int cmd_observe(const std::vector<std::string>& args);
int cmd_plan(const std::vector<std::string>& args);
int cmd_export(const std::vector<std::string>& args);
int cmd_import(const std::vector<std::string>& args);
int cmd_stability(const std::vector<std::string>& args);

}  // namespace segwave
