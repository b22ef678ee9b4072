// Running the `study` executable from tests: spawn, wait, kill.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace segwave::e2e {

struct Child {
  pid_t pid = -1;
};

struct SpawnOptions {
  bool new_process_group = false;  // the child leads a process group of its own
  bool ignore_sigchld = false;     // SIGCHLD ignored in the child (inherited across exec)
};

// Starts `args[0]` with `args`, stdout and stderr appended to `log`, with `env` added to the
// environment ("NAME=value"; replacing a variable of that name).
Child spawn(const std::vector<std::string>& args, const std::string& log, const std::vector<std::string>& env = {},
            const SpawnOptions& options = {});

// Waits for the child; returns its exit code, or 128 + signal if a signal ended it.
int wait_exit(Child c);

// Waits at most `seconds`; returns true and sets `code` if it ended.
bool wait_exit_for(Child c, double seconds, int& code);

// The whole content of a file ("" if it cannot be read).
std::string slurp(const std::string& path);

}  // namespace segwave::e2e
