// Small helpers shared by the sub-commands.
#pragma once

#include <boost/program_options.hpp>

#include <string>
#include <vector>

#include "commands.h"

namespace segwave {

// Parses `args` against `desc`; unknown options and bad values become UsageError naming the
// option. Returns false (after printing the help) when --help was given.
bool parse_options(const std::string& command, const std::vector<std::string>& args,
                   const boost::program_options::options_description& desc,
                   boost::program_options::variables_map& vm,
                   const boost::program_options::positional_options_description* positional = nullptr);

// 17 significant digits: parses back to the same double.
std::string format_double(double v);

// `digits` significant digits, as %g writes them (for messages and tables).
std::string format_g(double v, int digits = 6);

// Adds --take-over (check_study_host, study_lock.h) to a command that uses a study's output.
void add_take_over_option(boost::program_options::options_description& desc, bool* take_over);

// This machine's host name ("?" when unknown).
std::string host_name();

// `s` without trailing newlines and spaces.
std::string trim_end(std::string s);

// "SIGTERM", "SIGKILL", ... ("signal" for the rare ones).
const char* signal_name(int sig);

// Human-readable seconds: "42 s", "3 min 05 s", "2 h 10 min".
std::string format_duration(double seconds);

}  // namespace segwave
