// Hostile text files: sweep files (TOML), a run's params.txt and progress.txt, each truncated at
// every offset, with seeded random bit flips, and hand-made hostile content (huge numbers, NaN,
// wrong types, deep nesting, huge arrays, binary junk, huge files). Each read either works or
// gives its reader's error naming the file; never a crash, a hang or a sanitizer report.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "corpus.h"
#include "progress.h"
#include "run_dir.h"
#include "sweep.h"
#include "tiny_state.h"
#include "worker.h"

using namespace segwave;
using namespace segwave::hostile;

namespace {

const char* const kValidSweep = R"toml(# a valid sweep: the base of the corpus
[study]
name = "hostile"
output = "hostile-results"
jobs = 1
threads = 1

[drum]
radius = 0.010
length = 0.020

[particles]
n_total = 0
settle_speed_fraction = 0.03

[run]
duration = 0.05
sample_interval = 0.005
checkpoint_interval = 0.01

[sweep]
density_ratio = [0.5, 1.0, 2.0]
replicas = 2
)toml";

class HostileText : public Scratch {
 protected:
  // "" when the sweep loads, else the SweepError; fails on anything else or a message that does
  // not start with the file.
  std::string sweep_outcome(const std::string& text) {
    const fs::path file = dir_ / "sweep.toml";
    write_text(file, text);
    try {
      load_sweep(file);
      return "";
    } catch (const SweepError& e) {
      EXPECT_EQ(std::string(e.what()).rfind(file.string(), 0), 0u) << "the message does not start with the file: "
                                                                   << e.what();
      return e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not a SweepError: " << e.what();
      return e.what();
    }
  }

  // "" when params.txt reads (parses and validates), else the error naming the file.
  std::string params_outcome(const std::string& text) {
    const fs::path file = dir_ / kParamsFile;
    write_text(file, text);
    try {
      read_params_file(file);
      return "";
    } catch (const std::invalid_argument& e) {
      EXPECT_TRUE(has(e.what(), file.string())) << "the message does not name the file: " << e.what();
      return e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not an invalid_argument: " << e.what();
      return e.what();
    }
  }

  // "" when progress.txt reads, else the error naming the file (read_progress never throws).
  std::string progress_outcome(const std::string& text) {
    write_text(dir_ / kProgressFile, text);
    std::string error;
    const auto p = read_progress(dir_, &error);
    if (p) return "";
    EXPECT_TRUE(has(error, (dir_ / kProgressFile).string())) << "the message does not name the file: " << error;
    return error.empty() ? "?" : error;
  }
};

std::string repeated(const std::string& s, std::size_t n) {
  std::string out;
  out.reserve(s.size() * n);
  for (std::size_t i = 0; i < n; ++i) out += s;
  return out;
}

std::string junk(std::size_t n, uint64_t seed) {
  std::string out(n, '\0');
  for (char& c : out) {
    seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
    c = static_cast<char>(seed);
  }
  return out;
}

// The valid sweep with `line` ("key = value") in table `table`, in place of the key's line there.
std::string sweep_with(const std::string& table, const std::string& line) {
  std::string s = kValidSweep;
  const std::size_t eq = line.find(" = ");
  if (eq != std::string::npos) {
    const std::size_t old = s.find("\n" + line.substr(0, eq + 3), s.find("[" + table + "]\n"));
    if (old != std::string::npos) s.erase(old + 1, s.find('\n', old + 1) - old);
  }
  const std::size_t at = s.find("[" + table + "]\n");
  if (at == std::string::npos) return s + "\n[" + table + "]\n" + line + "\n";
  const std::size_t after = at + table.size() + 3;
  return s.substr(0, after) + line + "\n" + s.substr(after);
}

}  // namespace

TEST_F(HostileText, TheValidFilesRead) {
  EXPECT_EQ(sweep_outcome(kValidSweep), "");
  EXPECT_EQ(params_outcome(canonical_text(tiny_params())), "");
  Progress p;
  p.phase = Phase::running;
  p.host = "host";
  EXPECT_EQ(progress_outcome(format_progress(p)), "");
}

TEST_F(HostileText, SweepTruncatedAtEveryOffsetOrFlippedIsAnErrorOrASweep) {
  const std::string valid = kValidSweep;
  for (std::size_t n = 0; n < valid.size(); ++n) {
    SCOPED_TRACE("truncated to " + std::to_string(n) + " bytes");
    sweep_outcome(valid.substr(0, n));
  }
  const std::vector<char> bytes(valid.begin(), valid.end());
  int errors = 0;
  for (const Flipped& f : bit_flips(bytes, 300, 1, 3)) {
    SCOPED_TRACE(f.where);
    errors += !sweep_outcome(std::string(f.bytes.begin(), f.bytes.end())).empty();
  }
  EXPECT_GT(errors, 150);
}

TEST_F(HostileText, SweepWithHostileValuesIsAnErrorNamingTheKey) {
  struct Case {
    std::string table, line, named;
  };
  const std::vector<Case> cases = {
      {"drum", "radius = 1e400", ""},  // not even TOML: a float out of range
      {"drum", "radius = 1e300", "particles, more than a scene may hold"},
      {"drum", "radius = nan", "drum.radius"},
      {"drum", "radius = -inf", "drum.radius"},
      {"drum", "radius = \"wide\"", "drum.radius"},
      {"drum", "radius = [0.01, 0.02]", "drum.radius"},
      {"drum", "radius = {a = 1}", "drum.radius"},
      {"drum", "radius = 1979-05-27", "drum.radius"},
      {"particles", "n_total = 9223372036854775807", "n_total"},
      {"particles", "n_total = 99999999999999999999999", ""},  // out of TOML's integer range
      {"particles", "n_total = -1", "n_total"},
      {"particles", "n_total = 100000000000", "n_total"},
      {"drum", "radius = 1000.0", "particles, more than a scene may hold"},
      {"particles", "n_total = 1.5", "n_total"},
      {"particles", "n_total = true", "n_total"},
      {"run", "duration = 1e308", "duration"},
      {"run", "duration = nan", "duration"},
      {"run", "sample_interval = 5e-324", "sample_interval"},
      {"study", "jobs = 4294967297", "jobs"},
      {"study", "threads = -2147483649", "threads"},
      {"study", "output = \"\"", "output"},

      {"sweep", "replicas = 1000000000000", "replicas"},
      {"sweep", "density_ratio = [nan]", "density_ratio"},
      {"sweep", "density_ratio = [1e309]", ""},
      {"sweep", "density_ratio = [\"a\", 1]", "density_ratio"},
      {"sweep", "density_ratio = []", "density_ratio"},
      // Huge arrays: a million ratios, a million-element nested array.
      {"sweep", "density_ratio = [" + repeated("1.0, ", 1000000) + "1.0]", "density_ratio"},
      {"sweep", "extra = [" + repeated("[1], ", 100000) + "[1]]", "extra"},
      // Deep nesting: arrays, inline tables and dotted keys thousands of levels deep.
      {"sweep", "density_ratio = " + repeated("[", 100000) + repeated("]", 100000), ""},
      {"sweep", "x = " + repeated("{a = ", 100000) + "1" + repeated("}", 100000), ""},
      {"sweep", repeated("a.", 20000) + "a = 1", ""},
      {"sweep", repeated("[", 100000), ""},
  };
  // A long name is no damage: it loads (or is refused for another reason), never a crash.
  sweep_outcome(sweep_with("study", "name = \"" + std::string(100000, 'x') + "\""));
  for (const Case& c : cases) {
    SCOPED_TRACE("[" + c.table + "] " + c.line.substr(0, 80));
    const std::string why = sweep_outcome(sweep_with(c.table, c.line));
    EXPECT_NE(why, "");
    if (!c.named.empty()) {
      EXPECT_TRUE(has(why, c.named)) << why.substr(0, 400);
    }
  }
  // Two particles in a drum of 1000 km: 1e17 lattice cells to walk, refused at once.
  const std::string wide = sweep_with("drum", "radius = 1e6");
  const std::string two = sweep_with("particles", "n_small = 1\nn_large = 1");
  const std::size_t at = two.find("[particles]");
  const std::string both = wide.substr(0, wide.find("[particles]")) + two.substr(at);
  EXPECT_TRUE(has(sweep_outcome(both), "placement lattice cells")) << sweep_outcome(both);
  // Whole tables of the wrong kind, deep table headers, junk, NUL bytes, invalid UTF-8.
  for (const std::string& text :
       {std::string("drum = 3\n"), std::string("[[drum]]\nradius = 0.01\n"),
        std::string("[") + repeated("a.", 20000) + "a]\n", junk(5000, 3), std::string(4096, '\0'),
        std::string(kValidSweep) + "\xff\xfe\n", std::string("[study]\nname = \"\xc3\x28\"\n"),
        std::string(kValidSweep) + "\n# " + std::string(10 << 20, 'x') + "\n[bad]\n"}) {
    SCOPED_TRACE(text.substr(0, 40));
    EXPECT_NE(sweep_outcome(text), "");
  }
}

TEST_F(HostileText, ParamsFileTruncatedAtEveryOffsetOrFlippedIsAnErrorOrParameters) {
  const std::string valid = canonical_text(tiny_params());
  int errors = 0;
  for (std::size_t n = 0; n < valid.size(); ++n) {
    SCOPED_TRACE("truncated to " + std::to_string(n) + " bytes");
    errors += !params_outcome(valid.substr(0, n)).empty();
  }
  EXPECT_GT(errors, static_cast<int>(valid.size()) * 9 / 10);
  const std::vector<char> bytes(valid.begin(), valid.end());
  for (const Flipped& f : bit_flips(bytes, 400, 2, 3)) {
    SCOPED_TRACE(f.where);
    params_outcome(std::string(f.bytes.begin(), f.bytes.end()));
  }
}

TEST_F(HostileText, ParamsFileWithHostileValuesIsAnErrorNamingTheKey) {
  const std::string valid = canonical_text(tiny_params());
  const auto with = [&](const std::string& key, const std::string& value) {
    const std::size_t at = valid.find("\n" + key + " = ");
    EXPECT_NE(at, std::string::npos) << key;
    const std::size_t from = at + key.size() + 4, to = valid.find('\n', from);
    return valid.substr(0, from) + value + valid.substr(to);
  };
  struct Case {
    std::string key, value;
  };
  for (const Case& c : std::vector<Case>{
           {"drum.radius", "1e400"},
           {"drum.radius", "nan"},
           {"drum.radius", "inf"},
           {"drum.radius", "0.01 m"},
           {"drum.radius", ""},
           {"drum.radius", "true"},
           {"scene.n_total", "99999999999999999999"},
           {"scene.n_total", "-5"},
           {"scene.n_total", "1.5"},
           {"scene.seed", "-1"},
           {"observe.segregation.rings", "4294967297"},  // wraps to 1 in an int
           {"observe.segregation.shuffles", "-2147483649"},
           {"numerics.integrator", "euler"},
           {"contact.rotation", "yes"},
       }) {
    SCOPED_TRACE(c.key + " = " + c.value);
    const std::string why = params_outcome(with(c.key, c.value));
    EXPECT_TRUE(has(why, c.key)) << "[" << why << "]";
  }
  // A repeated key, an unknown one, a line without " = ", junk, NUL bytes, a huge file.
  const std::string first_line = valid.substr(0, valid.find('\n') + 1);
  for (const std::string& text : {valid + first_line, valid + "drum.colour = red\n", valid + "drum.radius\n",
                                  junk(3000, 5), std::string(2000, '\0'), valid + std::string(1 << 20, '#')}) {
    SCOPED_TRACE(text.substr(0, 40));
    EXPECT_NE(params_outcome(text), "");
  }
  EXPECT_TRUE(has(params_outcome(valid + first_line), "repeated")) << params_outcome(valid + first_line);
  // Not a regular file, missing.
  fs::remove(dir_ / kParamsFile);
  fs::create_directory(dir_ / kParamsFile);
  try {
    read_params_file(dir_ / kParamsFile);
    ADD_FAILURE() << "a directory was read";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(has(e.what(), (dir_ / kParamsFile).string())) << e.what();
  }
}

TEST_F(HostileText, ProgressFileTruncatedFlippedOrHostileIsAnErrorOrProgress) {
  Progress p;
  p.phase = Phase::settling;
  p.step = 12;
  p.total_steps = 3000;
  p.time = 0.25;
  p.duration = 1;
  p.particle_steps_per_s = 1.5e6;
  p.eta_s = 30;
  p.settle_time = 0.1;
  p.settle_value = 0.02;
  p.settle_threshold = 0.01;
  p.pid = 4242;
  p.host = "node7";
  p.updated = 1.7e9;
  p.slurm_task = "123_4";
  const std::string valid = format_progress(p);
  for (std::size_t n = 0; n < valid.size(); ++n) {
    SCOPED_TRACE("truncated to " + std::to_string(n) + " bytes");
    progress_outcome(valid.substr(0, n));
  }
  const std::vector<char> bytes(valid.begin(), valid.end());
  for (const Flipped& f : bit_flips(bytes, 300, 3, 3)) {
    SCOPED_TRACE(f.where);
    progress_outcome(std::string(f.bytes.begin(), f.bytes.end()));
  }
  for (const std::string& text :
       {std::string("status = running\nstep = 99999999999999999999\n"), std::string("status = running\ntime = 1e400\n"),
        std::string("status = running\ntime = nan\n"), std::string("status = running\nstep = -1\n"),
        std::string("status = running\nstep = 1.5\n"), std::string("status = sleeping\n"),
        std::string("step = 1\n"), std::string("status = running\nhost = ") + std::string(100000, 'h') + "\n",
        std::string("status = running\n") + std::string(1 << 20, '\n'), junk(3000, 9), std::string(500, '\0')}) {
    SCOPED_TRACE(text.substr(0, 40));
    EXPECT_NE(progress_outcome(text), "");
  }
  // A directory in its place.
  fs::remove(dir_ / kProgressFile);
  fs::create_directory(dir_ / kProgressFile);
  std::string error;
  EXPECT_FALSE(read_progress(dir_, &error).has_value());
  EXPECT_TRUE(has(error, (dir_ / kProgressFile).string())) << error;
}
