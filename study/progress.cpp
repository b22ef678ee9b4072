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

namespace {

// The one list of progress.txt's values: the writer and the parser both go through it.
struct IntField {
  const char* key;
  int64_t Progress::*member;
};
struct RealField {
  const char* key;
  double Progress::*member;
};
constexpr IntField kInts[] = {{"step", &Progress::step},
                              {"total_steps", &Progress::total_steps},
                              {"samples", &Progress::samples},
                              {"pid", &Progress::pid}};
constexpr RealField kReals[] = {{"time", &Progress::time},
                                {"duration", &Progress::duration},
                                {"particle_steps_per_s", &Progress::particle_steps_per_s},
                                {"eta_s", &Progress::eta_s},
                                {"settle_time", &Progress::settle_time},
                                {"settle_value", &Progress::settle_value},
                                {"settle_threshold", &Progress::settle_threshold},
                                {"updated", &Progress::updated}};
struct TextField {
  const char* key;
  std::string Progress::*member;
  std::size_t max;  // longer values are cut when read
};
constexpr TextField kTexts[] = {{"host", &Progress::host, 255}, {"slurm_task", &Progress::slurm_task, 64}};

}  // namespace

std::string format_progress(const Progress& p) {
  std::string out = std::string("status = ") + phase_name(p.phase) + "\n";
  for (const IntField& f : kInts) out += std::string(f.key) + " = " + std::to_string(p.*f.member) + "\n";
  for (const RealField& f : kReals)
    if (std::isfinite(p.*f.member)) out += std::string(f.key) + " = " + number(p.*f.member) + "\n";
  for (const TextField& f : kTexts)
    if (!(p.*f.member).empty()) out += std::string(f.key) + " = " + p.*f.member + "\n";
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
      bool ok = true;
      if (key == "status") {
        ok = false;
        for (Phase ph : kPhases)
          if (value == phase_name(ph)) {
            p.phase = ph;
            ok = has_status = true;
          }
      }
      for (const IntField& f : kInts)
        if (key == f.key) ok = parse_int(value, p.*f.member) && p.*f.member >= 0;
      for (const RealField& f : kReals)
        if (key == f.key) ok = parse_real(value, p.*f.member);
      for (const TextField& f : kTexts)
        if (key == f.key) p.*f.member = std::string(value.substr(0, f.max));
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
