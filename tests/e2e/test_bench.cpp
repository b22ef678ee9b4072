// `study bench` as the benchmark scripts drive it: the JSON line, and `--alternate`, whose one
// run with changing thread counts must compute the very steps of a plain run (same state_hash).
#include <gtest/gtest.h>
#include <sched.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "process.h"

using namespace segwave;
namespace fs = std::filesystem;

namespace {

fs::path bench_dir(const std::string& name) {
  const fs::path d = fs::path(SEGWAVE_TEST_TMP) / "bench" / (name + "-" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A loose lattice of 2 mm (z < 0) and 4 mm (z > 0) spheres in the lower half of the paper
// drum (radius 35 mm, length 70 mm), in the reference bed's data format, with velocities of
// up to 0.5 m/s in a fixed pattern: they collide and need list rebuilds every few hundred steps.
fs::path write_lattice(const fs::path& dir) {
  const fs::path p = dir / "lattice.data";
  std::ostringstream atoms, velocities;
  int n = 0;
  for (int type = 1; type <= 2; ++type) {
    const double d = type == 1 ? 0.002 : 0.004, gap = 1.05 * d;
    for (double z = type == 1 ? -0.033 : 0.003; type == 1 ? z < -0.003 : z < 0.033; z += gap)
      for (double y = -0.032; y < -0.012; y += gap)
        for (double x = -0.02; x < 0.02; x += gap) {
          if (std::hypot(x, y) > 0.035 - d) continue;
          atoms << ++n << " " << type << " " << d << " 2500 " << x << " " << y << " " << z << "\n";
          velocities << n << " " << 0.5 * std::sin(1.7 * n) << " " << 0.5 * std::cos(2.3 * n) << " "
                     << 0.5 * std::sin(0.9 * n) << " 0 0 0\n";
        }
  }
  std::ofstream(p) << "lattice for the bench test\n\n" << n << " atoms\n2 atom types\n\n"
                   << "-0.036 0.036 xlo xhi\n-0.036 0.036 ylo yhi\n-0.036 0.036 zlo zhi\n\nAtoms\n\n"
                   << atoms.str() << "\nVelocities\n\n" << velocities.str();
  return p;
}

std::string slurp(const fs::path& p) { return e2e::slurp(p.string()); }

int bench(const fs::path& dir, const std::vector<std::string>& args, std::string& out) {
  std::vector<std::string> argv = {SEGWAVE_STUDY_BINARY, "bench"};
  argv.insert(argv.end(), args.begin(), args.end());
  const fs::path log = dir / "bench.out";
  fs::remove(log);
  const int code = e2e::wait_exit(e2e::spawn(argv, log.string()));
  out = slurp(log);
  return code;
}

std::string field(const std::string& json, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex("\"" + key + "\": (\"[^\"]*\"|[-0-9.e]+)"))) return "";
  return m[1];
}

}  // namespace

TEST(Bench, AlternatingThreadCountsComputeTheStepsOfAPlainRun) {
  const fs::path dir = bench_dir("alternate");
  const std::string data = write_lattice(dir).string();
  const std::vector<std::string> common = {"--initial", data, "--dt", "2e-6", "--warmup", "100", "--steps", "1200",
                                           "--format", "json"};
  std::string plain, mixed;
  std::vector<std::string> a = common;
  a.insert(a.end(), {"--threads", "1"});
  ASSERT_EQ(bench(dir, a, plain), 0) << plain;
  std::vector<std::string> b = common;
  b.insert(b.end(), {"--alternate", "2,1,3", "--block", "100"});
  ASSERT_EQ(bench(dir, b, mixed), 0) << mixed;
  const std::string hash = field(plain, "state_hash");
  ASSERT_FALSE(hash.empty()) << plain;
  EXPECT_EQ(field(mixed, "state_hash"), hash) << mixed;
  ASSERT_NE(field(plain, "neighbor_rebuilds"), "0") << "the timed steps must span list rebuilds: " << plain;
  EXPECT_EQ(field(mixed, "neighbor_rebuilds"), field(plain, "neighbor_rebuilds"));
  EXPECT_EQ(field(mixed, "contacts_per_particle"), field(plain, "contacts_per_particle"));
  EXPECT_EQ(field(mixed, "rounds"), "4");  // 1200 steps / (3 counts x 100 steps)
  // Each count's blocks: a third of the steps, and the first count's speed-up over itself is 1.
  EXPECT_NE(mixed.find("{\"threads\": 2, \"steps\": 400, "), std::string::npos) << mixed;
  EXPECT_NE(mixed.find("{\"threads\": 3, \"steps\": 400, "), std::string::npos) << mixed;
  EXPECT_NE(mixed.find("\"speedup\": 1.0000, \"speedup_round_median\": 1.0000"), std::string::npos) << mixed;
}

// --per-cpu: the one-thread blocks run once bound to each CPU the process may use; still the
// steps of a plain run.
TEST(Bench, PerCpuOneThreadBlocksComputeTheStepsOfAPlainRunToo) {
  const fs::path dir = bench_dir("per-cpu");
  const std::string data = write_lattice(dir).string();
  cpu_set_t set;
  CPU_ZERO(&set);
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  const int cpus = CPU_COUNT(&set);
  const int64_t steps = 2 * (cpus + 1) * 60;  // two rounds: one block per CPU, one with 2 threads
  std::string plain, mixed;
  ASSERT_EQ(bench(dir, {"--initial", data, "--dt", "2e-6", "--warmup", "100", "--steps", std::to_string(steps),
                        "--threads", "2", "--format", "json"},
                  plain),
            0)
      << plain;
  ASSERT_EQ(bench(dir, {"--initial", data, "--dt", "2e-6", "--warmup", "100", "--steps", std::to_string(steps),
                        "--alternate", "1,2", "--per-cpu", "--block", "60", "--format", "json"},
                  mixed),
            0)
      << mixed;
  EXPECT_EQ(field(mixed, "state_hash"), field(plain, "state_hash")) << mixed;
  EXPECT_EQ(field(mixed, "rounds"), "2");
  std::size_t bound = 0;
  for (std::size_t at = mixed.find("{\"cpu\": "); at != std::string::npos; at = mixed.find("{\"cpu\": ", at + 1)) ++bound;
  EXPECT_EQ(bound, static_cast<std::size_t>(cpus)) << mixed;
  EXPECT_NE(mixed.find("{\"threads\": 1, \"steps\": " + std::to_string(2 * cpus * 60) + ", "), std::string::npos) << mixed;
}

TEST(Bench, BadAlternateOptionsAreRefusedNamingTheValue) {
  const fs::path dir = bench_dir("refused");
  const struct {
    std::vector<std::string> args;
    std::string message;
  } cases[] = {
      {{"--alternate", "1"}, "--alternate = \"1\": give two or more thread counts"},
      {{"--alternate", "1,0"}, "--alternate = \"1,0\": \"0\" is not a thread count; allowed: integers >= 1"},
      {{"--alternate", "2,2"}, "--alternate = \"2,2\": thread count 2 appears twice"},
      {{"--alternate", "1,2", "--threads", "2"}, "--threads = 2 and --alternate = \"1,2\": give one of them"},
      {{"--alternate", "1,2", "--steps", "3000"},
       "--steps = 3000: with --alternate = \"1,2\" and --block = 1000 it must be a multiple of 2000"},
      {{"--alternate", "1,2", "--block", "-5"}, "--block = -5: must be > 0"},
      {{"--block", "10"}, "--block = 10: only with --alternate"},
      {{"--per-cpu"}, "--per-cpu: only with --alternate"},
      {{"--alternate", "2,3", "--per-cpu"}, "--per-cpu with --alternate = \"2,3\": the list must contain 1"},
  };
  for (const auto& c : cases) {
    std::string out;
    EXPECT_EQ(bench(dir, c.args, out), 2) << out;
    EXPECT_NE(out.find(c.message), std::string::npos) << out;
  }
}

// --variant: the plain run and each variant timed side by side in alternating blocks, each from
// the same warmed-up state. The base computes the steps of a plain run; a variant computes its
// own steps, the same for any thread count and from run to run.
TEST(Bench, VariantsRunSideBySideEachWithItsOwnDeterministicBits) {
  const fs::path dir = bench_dir("variants");
  const std::string data = write_lattice(dir).string();
  const std::vector<std::string> common = {"--initial", data, "--dt", "2e-6", "--warmup", "100", "--steps", "600",
                                           "--format", "json"};
  std::string plain, one, two;
  std::vector<std::string> a = common;
  a.insert(a.end(), {"--threads", "1"});
  ASSERT_EQ(bench(dir, a, plain), 0) << plain;
  const auto with_variants = [&](const char* threads) {
    std::vector<std::string> v = common;
    v.insert(v.end(), {"--threads", threads, "--block", "100", "--variant", "numerics.integrator=predictor_verlet",
                       "--variant", "contact.wall_friction=viscous, contact.rotation=false"});
    return v;
  };
  ASSERT_EQ(bench(dir, with_variants("1"), one), 0) << one;
  ASSERT_EQ(bench(dir, with_variants("2"), two), 0) << two;
  std::vector<std::string> hashes;
  std::smatch m;
  for (std::string rest = one; std::regex_search(rest, m, std::regex("\"state_hash\": \"([0-9a-f]+)\"")); rest = m.suffix())
    hashes.push_back(m[1]);
  ASSERT_EQ(hashes.size(), 3u) << one;
  EXPECT_EQ("\"" + hashes[0] + "\"", field(plain, "state_hash")) << "the base must be the plain run";
  EXPECT_NE(hashes[1], hashes[0]);
  EXPECT_NE(hashes[2], hashes[0]);
  EXPECT_EQ(std::regex_replace(one, std::regex("\"(seconds|particle_steps_per_s|cost|cost_round_median|setup_seconds)"
                                               "\": [-0-9.e]+"), ""),
            std::regex_replace(two, std::regex("\"(seconds|particle_steps_per_s|cost|cost_round_median|setup_seconds)"
                                               "\": [-0-9.e]+"), ""))
      << "one and two threads must give the same steps for every variant";
  EXPECT_NE(one.find("\"variant\": \"base\", "), std::string::npos) << one;
  EXPECT_NE(one.find("\"variant\": \"numerics.integrator=predictor_verlet\", "), std::string::npos) << one;
  EXPECT_EQ(field(one, "rounds"), "6");
}

TEST(Bench, BadVariantsAreRefusedNamingTheValue) {
  const fs::path dir = bench_dir("variants-refused");
  const struct {
    std::vector<std::string> args;
    std::string message;
  } cases[] = {
      {{"--variant", "numerics.integrater=predictor_verlet"}, "unknown parameter \"numerics.integrater\""},
      {{"--variant", "numerics.integrator"}, "\"numerics.integrator\" is not key=value"},
      {{"--variant", "numerics.integrator=symplectic_euler"}, "retired"},
      {{"--variant", "contact.rotation=maybe"}, "contact.rotation = maybe: not true or false"},
      {{"--variant", "numerics.skin=-1"}, "numerics.skin = -1: must be >= 0"},
      {{"--variant", "contact.rotation=false", "--steps", "1500"},
       "--steps = 1500: with --variant it must be a multiple of --block = 1000"},
      {{"--variant", "contact.rotation=false", "--alternate", "1,2"}, "--alternate and --variant: give one of them"},
      {{"--length-scale", "2"}, "--length-scale: only with --initial"},
      {{"--length-scale", "0"}, "--length-scale = 0: must be > 0"},
  };
  for (const auto& c : cases) {
    std::string out;
    EXPECT_EQ(bench(dir, c.args, out), 2) << out;
    EXPECT_NE(out.find(c.message), std::string::npos) << out;
  }
}

// --length-scale F repeats the bed along the axis into a drum F times as long (cost growth): two
// copies hold twice the spheres (the lattice keeps clear of the caps), and the long drum keeps
// the bits for any thread count.
TEST(Bench, LengthScaleRepeatsTheBedAlongTheAxis) {
  const fs::path dir = bench_dir("length-scale");
  const std::string data = write_lattice(dir).string();
  std::string base, twice, twice2, half;
  const auto run = [&](const char* scale, const char* threads, std::string& out) {
    return bench(dir, {"--initial", data, "--dt", "2e-6", "--warmup", "20", "--steps", "100", "--threads", threads,
                       "--length-scale", scale, "--format", "json"},
                 out);
  };
  ASSERT_EQ(run("1", "1", base), 0) << base;
  ASSERT_EQ(run("2", "1", twice), 0) << twice;
  ASSERT_EQ(run("2", "2", twice2), 0) << twice2;
  ASSERT_EQ(run("0.5", "1", half), 0) << half;
  const int n = std::stoi(field(base, "particles"));
  EXPECT_EQ(std::stoi(field(twice, "particles")), 2 * n);
  // Half the drum: the small spheres of the lattice's low half (z < -0.003 m), those wholly below
  // the new cap at 35 mm from the low one.
  EXPECT_LT(std::stoi(field(half, "particles")), n);
  EXPECT_GT(std::stoi(field(half, "particles")), n / 4);
  EXPECT_EQ(field(twice, "state_hash"), field(twice2, "state_hash"));
  EXPECT_GT(std::stod(field(twice, "bytes_per_particle")), 100.0) << twice;  // state alone is 200+ bytes
}

// bench/cost-growth drives the above: one row per length scale, speeds, bytes per sphere and the
// hash check against a plain one-thread run of the same steps.
TEST(Bench, CostGrowthScriptTabulatesSpeedAndMemoryPerSize) {
  const fs::path dir = bench_dir("cost-growth");
  const std::string data = write_lattice(dir).string();
  std::string lattice;
  ASSERT_EQ(bench(dir, {"--initial", data, "--dt", "2e-6", "--warmup", "0", "--steps", "1", "--threads", "1",
                        "--format", "json"},
                  lattice),
            0);
  const std::string n = field(lattice, "particles");
  const fs::path json = dir / "growth.json";
  const int code = e2e::wait_exit(e2e::spawn(
      {"/usr/bin/python3", std::string(SEGWAVE_SOURCE_DIR) + "/bench/cost-growth", "--study", SEGWAVE_STUDY_BINARY,
       "--initial", data, "--bed-particles", n, "--length-scales", "1,2", "--work", "2e5", "--rounds", "2",
       "--warmup-steps", "20", "--check-hash", "--json", json.string()},
      (dir / "growth.out").string()));
  const std::string out = slurp(dir / "growth.out");
  ASSERT_EQ(code, 0) << out;
  const std::string rows = slurp(json);
  EXPECT_NE(rows.find("\"hash_ok\": true"), std::string::npos) << rows;
  EXPECT_EQ(rows.find("\"hash_ok\": false"), std::string::npos) << rows;
  EXPECT_NE(rows.find("\"particles\": " + std::to_string(2 * std::stoi(n))), std::string::npos) << rows;
  EXPECT_NE(out.find("bytes/sph"), std::string::npos) << out;
  // The chart of it: a PNG; a file without rows is refused with a message and writes nothing.
  const fs::path png = dir / "growth.png";
  ASSERT_EQ(e2e::wait_exit(e2e::spawn({"/usr/bin/python3", std::string(SEGWAVE_SOURCE_DIR) + "/scripts/plot_cost_growth.py",
                                        json.string(), "--out", png.string()},
                                       (dir / "plot.out").string())),
            0)
      << slurp(dir / "plot.out");
  EXPECT_EQ(slurp(png).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  std::ofstream(dir / "empty.json") << "{\"rows\": []}\n";
  EXPECT_EQ(e2e::wait_exit(e2e::spawn({"/usr/bin/python3", std::string(SEGWAVE_SOURCE_DIR) + "/scripts/plot_cost_growth.py",
                                        (dir / "empty.json").string(), "--out", (dir / "x.png").string()},
                                       (dir / "bad.out").string())),
            1);
  EXPECT_NE(slurp(dir / "bad.out").find("no \"rows\""), std::string::npos) << slurp(dir / "bad.out");
  EXPECT_FALSE(fs::exists(dir / "x.png"));
}

// bench/compare-builds times two builds side by side (ABBA rounds of `study bench --alternate 1,2
// --per-cpu`) and checks that every run of both ended in the same state_hash: here the same
// binary twice (exit 0), a wrapper that changes the hash (exit 1), one that reports a thousandth
// of the speed (exit 4), and usage errors (exit 2) that name the option and the value.
TEST(Bench, CompareBuildsScriptTimesTwoBuildsAndCatchesChangedBits) {
  const fs::path dir = bench_dir("compare-builds");
  const std::string data = write_lattice(dir).string();
  const std::string script = std::string(SEGWAVE_SOURCE_DIR) + "/bench/compare-builds";
  cpu_set_t set;
  CPU_ZERO(&set);
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  const int round_steps = 100 * (CPU_COUNT(&set) + 1);  // --block 100: one block per CPU, one with 2 threads
  const auto compare = [&](const std::string& base, const std::string& next, const std::vector<std::string>& more,
                           const std::string& name, std::string& out) {
    std::vector<std::string> argv = {script, "--base", base, "--new", next, "--initial", data, "--dt", "2e-6",
                                     "--warmup", "20", "--steps", std::to_string(2 * round_steps), "--block", "100",
                                     "--rounds", "2"};
    argv.insert(argv.end(), more.begin(), more.end());
    const fs::path log = dir / (name + ".out");
    const int code = e2e::wait_exit(e2e::spawn(argv, log.string()));
    out = slurp(log);
    return code;
  };

  // The same build twice: the same bits. Its speeds on a bed this small, in blocks of a few
  // milliseconds on a shared host, are noise (two-thread blocks have read 0.04x to 30x the other
  // build's), so --tolerance 1 accepts any speed here; the verdicts' arithmetic is checked below.
  const fs::path json = dir / "same.json";
  std::string out;
  ASSERT_EQ(compare(SEGWAVE_STUDY_BINARY, SEGWAVE_STUDY_BINARY, {"--tolerance", "1", "--json", json.string()}, "same",
                    out),
            0)
      << out;
  const std::string doc = slurp(json);
  EXPECT_NE(doc.find("\"hash_ok\": true"), std::string::npos) << doc;
  for (const char* t : {"1", "2"}) {
    const std::regex row("\\{\\s*\"threads\": " + std::string(t) + ",\\s*\"median_ratio\": [0-9.e+-]+,\\s*\"min_ratio\"");
    EXPECT_TRUE(std::regex_search(doc, row)) << "no ratios for " << t << " thread(s): " << doc;
  }
  EXPECT_TRUE(std::regex_search(doc, std::regex("\"build\": \"new\",\\s*\"round\": 1,"))) << doc;  // every run
  EXPECT_NE(out.find("1 thread: within 100 %"), std::string::npos) << out;
  EXPECT_NE(out.find("2 threads: within 100 %"), std::string::npos) << out;
  EXPECT_NE(out.find("state_hash: OK"), std::string::npos) << out;
  const std::string hash = field(doc, "state_hash");
  ASSERT_EQ(hash.size(), 18u) << doc;  // "0123456789abcdef", quotes included
  std::vector<std::string> tmp_files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp") != std::string::npos) tmp_files.push_back(e.path().string());
  EXPECT_TRUE(tmp_files.empty()) << "the JSON is written through a temporary file renamed into place";

  // A build whose bits differ: both hashes printed, exit 1.
  const fs::path changed = dir / "changed-bits";
  std::ofstream(changed) << "#!/bin/bash\nset -o pipefail\n\"" << SEGWAVE_STUDY_BINARY
                         << "\" \"$@\" | sed -e 's/\"state_hash\": \"[0-9a-f]*\"/\"state_hash\": \"00000000c0ffee00\"/'\n";
  fs::permissions(changed, fs::perms::owner_all);
  ASSERT_EQ(compare(SEGWAVE_STUDY_BINARY, changed.string(), {"--tolerance", "1"}, "changed", out), 1) << out;
  EXPECT_NE(out.find("MISMATCH"), std::string::npos) << out;
  EXPECT_NE(out.find(hash.substr(1, 16)), std::string::npos) << out;
  EXPECT_NE(out.find("00000000c0ffee00"), std::string::npos) << out;

  // A build a thousand times slower (same bits; far beyond the noise): both verdicts say so, exit 4.
  const fs::path slow = dir / "slow";
  std::ofstream(slow) << "#!/bin/bash\nset -o pipefail\n\"" << SEGWAVE_STUDY_BINARY
                      << "\" \"$@\" | /usr/bin/python3 -c 'import json, sys\n"
                         "d = json.loads(sys.stdin.read().strip().splitlines()[-1])\n"
                         "for b in d[\"by_threads\"]: b[\"particle_steps_per_s\"] /= 1000\n"
                         "print(json.dumps(d))'\n";
  fs::permissions(slow, fs::perms::owner_all);
  ASSERT_EQ(compare(SEGWAVE_STUDY_BINARY, slow.string(), {"--tolerance", "0.5"}, "slow", out), 4) << out;
  EXPECT_NE(out.find("1 thread: slower by "), std::string::npos) << out;
  EXPECT_NE(out.find("2 threads: slower by "), std::string::npos) << out;
  EXPECT_NE(out.find("state_hash: OK"), std::string::npos) << out;

  // Usage errors, before any run: steps that are not whole rounds, a missing binary.
  EXPECT_EQ(compare(SEGWAVE_STUDY_BINARY, SEGWAVE_STUDY_BINARY, {"--steps", "7"}, "steps", out), 2) << out;
  EXPECT_NE(out.find("--steps = 7"), std::string::npos) << out;
  EXPECT_NE(out.find("a multiple of --block x (CPUs + 1) = 100 x " + std::to_string(CPU_COUNT(&set) + 1) + " = " +
                     std::to_string(round_steps)),
            std::string::npos)
      << out;
  const std::string missing = (dir / "no-such-study").string();
  EXPECT_EQ(compare(missing, SEGWAVE_STUDY_BINARY, {}, "missing", out), 2) << out;
  EXPECT_NE(out.find("--base = " + missing), std::string::npos) << out;
  EXPECT_EQ(out.find("round 0"), std::string::npos) << "nothing runs after a usage error: " << out;
}
