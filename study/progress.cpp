#include "progress.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "run_dir.h"

namespace segwave {

namespace {

constexpr Phase kPhases[] = {Phase::placing, Phase::settling, Phase::running,
                             Phase::interrupted, Phase::done, Phase::failed};

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

bool parse_int(std::string_view s, int64_t& out) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parse_real(std::string_view s, double& out) {
  // strtod needs a terminated string; values are short (the line is bounded by the file cap).
  if (s.empty() || s.size() > 64) return false;
  char buf[72];
  std::memcpy(buf, s.data(), s.size());
  buf[s.size()] = '\0';
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(buf, &end);
  if (end != buf + s.size() || errno == ERANGE || !std::isfinite(v)) return false;
  out = v;
  return true;
}

}  // namespace

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::placing: return "placing";
    case Phase::settling: return "settling";
    case Phase::running: return "running";
    case Phase::interrupted: return "interrupted";
    case Phase::done: return "done";
    case Phase::failed: return "failed";
  }
  return "?";
}

std::string format_progress(const Progress& p) {
  std::string out;
  const auto line = [&](const char* key, const std::string& value) { out += std::string(key) + " = " + value + "\n"; };
  const auto real = [&](const char* key, double v) {
    if (std::isfinite(v)) line(key, number(v));
  };
  line("status", phase_name(p.phase));
  line("step", std::to_string(p.step));
  line("total_steps", std::to_string(p.total_steps));
  real("time", p.time);
  real("duration", p.duration);
  real("particle_steps_per_s", p.particle_steps_per_s);
  real("eta_s", p.eta_s);
  line("samples", std::to_string(p.samples));
  real("settle_time", p.settle_time);
  real("settle_value", p.settle_value);
  real("settle_threshold", p.settle_threshold);
  line("pid", std::to_string(p.pid));
  if (!p.host.empty()) line("host", p.host);
  real("updated", p.updated);
  if (!p.slurm_task.empty()) line("slurm_task", p.slurm_task);
  return out;
}

std::optional<Progress> parse_progress(std::string_view text, std::string* error) {
  const auto fail = [&](std::size_t line, const std::string& why) -> std::optional<Progress> {
    if (error) *error = (line ? "line " + std::to_string(line) + ": " : std::string()) + why;
    return std::nullopt;
  };
  try {
    if (text.size() > kMaxProgressBytes)
      return fail(0, std::to_string(text.size()) + " bytes; a progress file has at most " +
                         std::to_string(kMaxProgressBytes));
    Progress p;
    bool has_status = false;
    std::size_t line_no = 0;
    for (std::size_t at = 0; at < text.size();) {
      const std::size_t nl = text.find('\n', at);
      const std::string_view line = text.substr(at, nl == std::string_view::npos ? std::string_view::npos : nl - at);
      at = nl == std::string_view::npos ? text.size() : nl + 1;
      ++line_no;
      if (line.empty()) continue;
      const std::size_t eq = line.find(" = ");
      if (eq == std::string_view::npos) return fail(line_no, "not a \"key = value\" line");
      const std::string_view key = line.substr(0, eq), value = line.substr(eq + 3);
      const auto integer = [&](int64_t& field, int64_t lo) {
        return parse_int(value, field) && field >= lo;
      };
      const auto real = [&](double& field) { return parse_real(value, field); };
      bool ok = true;
      if (key == "status") {
        ok = false;
        for (Phase ph : kPhases)
          if (value == phase_name(ph)) {
            p.phase = ph;
            ok = has_status = true;
          }
      } else if (key == "step") {
        ok = integer(p.step, 0);
      } else if (key == "total_steps") {
        ok = integer(p.total_steps, 0);
      } else if (key == "samples") {
        ok = integer(p.samples, 0);
      } else if (key == "pid") {
        ok = integer(p.pid, 0);
      } else if (key == "time") {
        ok = real(p.time);
      } else if (key == "duration") {
        ok = real(p.duration);
      } else if (key == "particle_steps_per_s") {
        ok = real(p.particle_steps_per_s);
      } else if (key == "eta_s") {
        ok = real(p.eta_s);
      } else if (key == "settle_time") {
        ok = real(p.settle_time);
      } else if (key == "settle_value") {
        ok = real(p.settle_value);
      } else if (key == "settle_threshold") {
        ok = real(p.settle_threshold);
      } else if (key == "updated") {
        ok = real(p.updated);
      } else if (key == "host") {
        p.host = std::string(value.substr(0, 255));
      } else if (key == "slurm_task") {
        p.slurm_task = std::string(value.substr(0, 64));
      }
      if (!ok) {
        std::string shown(value.substr(0, 40));
        for (char& c : shown)
          if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
        return fail(line_no, std::string(key) + " = \"" + shown + (value.size() > 40 ? "...\"" : "\"") +
                                 ": not a valid value");
      }
    }
    if (!has_status) return fail(0, "no status line");
    return p;
  } catch (const std::exception& e) {  // only allocation can throw above
    return fail(0, e.what());
  }
}

std::optional<Progress> read_progress(const std::filesystem::path& run_dir, std::string* error) {
  const std::filesystem::path file = run_dir / kProgressFile;
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    if (errno != ENOENT && error) *error = file.string() + ": cannot read: " + std::strerror(errno);
    return std::nullopt;
  }
  std::string text(kMaxProgressBytes + 1, '\0');
  std::size_t got = 0;
  while (got < text.size()) {
    const ssize_t r = ::read(fd, text.data() + got, text.size() - got);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    got += static_cast<std::size_t>(r);
  }
  ::close(fd);
  text.resize(got);
  std::string why;
  auto p = parse_progress(text, &why);
  if (!p && error) *error = file.string() + ": " + why;
  return p;
}

void write_progress(const std::filesystem::path& run_dir, const Progress& p) {
  write_file_atomic(run_dir / kProgressFile, format_progress(p));
}

}  // namespace segwave
