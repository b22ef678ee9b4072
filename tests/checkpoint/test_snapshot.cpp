// Snapshots for looking at: contents round-trip, the same state gives the same bytes, and the
// XDMF sidecar lists every snapshot in step order as well-formed XML.
#include <gtest/gtest.h>

#include <cstdlib>
#include <map>
#include <regex>
#include <sstream>

#include "checkpoint.h"
#include "checkpoint_helpers.h"
#include "snapshot.h"

using namespace segwave;
using namespace segwave::checkpoint_test;

namespace {

// A small drum after a few steps (particles falling: velocities are not zero).
const SimulationState& falling_bed() {
  static const SimulationState s = [] {
    Simulation sim(place_particles(small_drum()));
    sim.run(30);
    return sim.state();
  }();
  return s;
}

SimulationState at_step(int64_t step) {
  SimulationState s = falling_bed();
  s.step = step;
  s.time = 1e-3 * static_cast<double>(step);
  return s;
}

std::string slurp(const fs::path& p) {
  const std::vector<char> b = read_bytes(p);
  return {b.begin(), b.end()};
}

// A minimal XML reader for the checks: elements with attributes and children; throws on
// anything not well-formed (unbalanced or misnested tags, bad attribute syntax, junk at the end).
struct Element {
  std::string name, text;
  std::map<std::string, std::string> attributes;
  std::vector<Element> children;
  std::vector<const Element*> all(const std::string& n) const {
    std::vector<const Element*> out;
    for (const auto& c : children)
      if (c.name == n) out.push_back(&c);
    return out;
  }
};

Element parse_xml(const std::string& xml) {
  std::vector<Element> stack(1);  // a document node holding the root
  std::size_t at = 0;
  const std::regex attribute(R"re(\s+([A-Za-z_:][-A-Za-z0-9_:.]*)="([^"<&]*)")re");
  while (at < xml.size()) {
    const std::size_t lt = xml.find('<', at);
    const std::string text = xml.substr(at, lt == std::string::npos ? std::string::npos : lt - at);
    stack.back().text += text;
    if (lt == std::string::npos) break;
    const std::size_t gt = xml.find('>', lt);
    if (gt == std::string::npos) throw std::runtime_error("unterminated tag at " + std::to_string(lt));
    const std::string tag = xml.substr(lt + 1, gt - lt - 1);
    at = gt + 1;
    if (tag[0] == '?' || tag[0] == '!') continue;  // declaration, DOCTYPE
    if (tag[0] == '/') {
      if (stack.size() < 2 || stack.back().name != tag.substr(1))
        throw std::runtime_error("misnested </" + tag.substr(1) + ">");
      Element done = std::move(stack.back());
      stack.pop_back();
      stack.back().children.push_back(std::move(done));
      continue;
    }
    const bool self_closing = tag.back() == '/';
    const std::string body = self_closing ? tag.substr(0, tag.size() - 1) : tag;
    const std::size_t name_end = std::min(body.find_first_of(" \t\n"), body.size());
    Element e;
    e.name = body.substr(0, name_end);
    std::string rest = body.substr(name_end);
    std::smatch m;
    while (std::regex_search(rest, m, attribute, std::regex_constants::match_continuous)) {
      if (!e.attributes.emplace(m[1], m[2]).second) throw std::runtime_error("attribute repeated in <" + e.name);
      rest = m.suffix();
    }
    if (rest.find_first_not_of(" \t\n") != std::string::npos)
      throw std::runtime_error("bad attributes in <" + tag + ">");
    if (self_closing) {
      stack.back().children.push_back(std::move(e));
    } else {
      stack.push_back(std::move(e));
    }
  }
  if (stack.size() != 1) throw std::runtime_error("unclosed <" + stack.back().name + ">");
  if (stack[0].children.size() != 1) throw std::runtime_error("not exactly one root element");
  if (stack[0].text.find_first_not_of(" \t\n") != std::string::npos) throw std::runtime_error("text outside the root");
  return stack[0].children[0];
}

std::string trimmed(const std::string& s) {
  const std::size_t b = s.find_first_not_of(" \t\n"), e = s.find_last_not_of(" \t\n");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

}  // namespace

class SnapshotFile : public ScratchDir {};

TEST_F(SnapshotFile, FileIsNamedByTheStepInTwelveDigits) {
  EXPECT_EQ(write_snapshot(dir_, at_step(1234)), dir_ / "snapshot-000000001234.h5");
  EXPECT_TRUE(fs::is_regular_file(dir_ / "snapshot-000000001234.h5"));
  EXPECT_EQ(list_snapshots(dir_), std::vector<fs::path>{dir_ / "snapshot-000000001234.h5"});  // no leftovers
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

TEST_F(SnapshotFile, ContentsRoundTripBitForBit) {
  const SimulationState& s = falling_bed();
  const Snapshot r = read_snapshot(write_snapshot(dir_ / "created/on/demand", s));
  EXPECT_EQ(r.step, s.step);
  EXPECT_TRUE(same_bits(r.time, s.time));
  EXPECT_TRUE(same_bits(r.drum_angle, s.drum_angle));
  EXPECT_TRUE(same_bits(r.id, s.id));
  EXPECT_TRUE(same_bits(r.species, s.species));
  EXPECT_TRUE(same_bits(r.radius, s.radius));
  EXPECT_TRUE(same_bits(r.position, s.position));
  EXPECT_TRUE(same_bits(r.velocity, s.velocity));
  EXPECT_EQ(r.drum.radius, s.params.drum.radius);
  EXPECT_EQ(r.drum.length, s.params.drum.length);
  EXPECT_EQ(r.drum.omega, s.params.drum.omega);
  EXPECT_EQ(r.drum.gravity, s.params.drum.gravity);
  for (int k = 0; k < kNumSpecies; ++k) {
    EXPECT_EQ(r.species_diameter[k], s.params.scene.species[k].diameter);
    EXPECT_EQ(r.species_density[k], s.params.scene.species[k].density);
  }
  EXPECT_EQ(r.params_hash, params_hash(s.params));
  EXPECT_FALSE(r.engine_version.empty());
  double speed = 0;
  for (const Vec3& v : r.velocity) speed = std::max(speed, v.norm());
  EXPECT_GT(speed, 0.0) << "the test state should be moving";
}

TEST_F(SnapshotFile, SameStateGivesIdenticalBytesAndRewritingReplacesTheFileIdentically) {
  const fs::path a = write_snapshot(dir_ / "a", falling_bed());
  const fs::path b = write_snapshot(dir_ / "b", falling_bed());
  const std::vector<char> first = read_bytes(a);
  EXPECT_EQ(first, read_bytes(b)) << "whole files differ";
  write_snapshot(dir_ / "a", falling_bed());  // as after a resume
  EXPECT_EQ(first, read_bytes(a));
  const Snapshot x = read_snapshot(a), y = read_snapshot(b);
  EXPECT_TRUE(same_bits(x.position, y.position) && same_bits(x.velocity, y.velocity) && same_bits(x.radius, y.radius) &&
              same_bits(x.species, y.species) && same_bits(x.id, y.id));
  // And the bytes of the values in the file are those of the state: the file holds them as stored.
  const SimulationState& s = falling_bed();
  EXPECT_NE(find_bytes(first, s.position.front().data(), s.size() * sizeof(Vec3)), std::string::npos);
}

TEST_F(SnapshotFile, IsLighterThanACheckpoint) {
  const SimulationState& s = falling_bed();
  write_checkpoint(dir_ / "c.h5", s);
  const auto snapshot = fs::file_size(write_snapshot(dir_, s));
  EXPECT_LT(snapshot, fs::file_size(dir_ / "c.h5") / 2);
  EXPECT_LT(snapshot, 80 * s.size() + 20000) << "about 61 bytes of data per particle plus metadata";
}

TEST_F(SnapshotFile, InconsistentStateIsRefused) {
  SimulationState s = falling_bed();
  s.id[0] = s.id[1];
  EXPECT_THROW(write_snapshot(dir_, s), SnapshotError);
  s = falling_bed();
  s.radius.pop_back();
  EXPECT_THROW(write_snapshot(dir_, s), SnapshotError);
  EXPECT_TRUE(list_snapshots(dir_).empty());
}

TEST_F(SnapshotFile, UnreadableFileGivesAClearError) {
  const auto message = [](const fs::path& p) {
    try {
      read_snapshot(p);
    } catch (const SnapshotError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(dir_ / "missing.h5").find("no such file"), std::string::npos);
  std::ofstream(dir_ / "text.h5") << "not HDF5\n";
  EXPECT_NE(message(dir_ / "text.h5").find("not an HDF5 file"), std::string::npos);
  write_checkpoint(dir_ / "c.h5", falling_bed());
  EXPECT_NE(message(dir_ / "c.h5").find("missing attribute snapshot_format_version"), std::string::npos)
      << message(dir_ / "c.h5");
}

TEST_F(SnapshotFile, IsNotMistakenForACheckpoint) {
  const fs::path p = write_snapshot(dir_, falling_bed());
  try {
    read_checkpoint(p);
    ADD_FAILURE() << "a snapshot was read as a checkpoint";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("missing attribute format_version of /segwave"), std::string::npos)
        << e.what();
  }
}

class XdmfSeries : public ScratchDir {};

TEST_F(XdmfSeries, ListsEverySnapshotInStepOrderAndLeavesOutDamagedOnes) {
  const std::vector<int64_t> steps = {1200, 0, 20, 5, 1000000000000};  // written out of order; 13 digits
  for (int64_t st : steps) write_snapshot(dir_, at_step(st));
  std::ofstream(dir_ / "snapshot-000000000007.h5") << "damaged";
  std::ofstream(dir_ / "snapshot-000000000009.h5.tmp-12345") << "a writer's leftover";
  std::vector<std::string> skipped;
  write_xdmf_series(dir_, &skipped);
  ASSERT_EQ(skipped.size(), 1u);
  EXPECT_NE(skipped[0].find("snapshot-000000000007.h5"), std::string::npos) << skipped[0];

  const std::string text = slurp(dir_ / kXdmfSeriesFile);
  Element root;
  ASSERT_NO_THROW(root = parse_xml(text)) << text;
  EXPECT_EQ(root.name, "Xdmf");
  EXPECT_EQ(root.attributes["Version"], "3.0");
  ASSERT_EQ(root.all("Domain").size(), 1u);
  const auto collections = root.all("Domain")[0]->all("Grid");
  ASSERT_EQ(collections.size(), 1u);
  const Element& series = *collections[0];
  EXPECT_EQ(series.attributes.at("GridType"), "Collection");
  EXPECT_EQ(series.attributes.at("CollectionType"), "Temporal");

  const std::vector<int64_t> expected = {0, 5, 20, 1200, 1000000000000};
  const auto grids = series.all("Grid");
  ASSERT_EQ(grids.size(), expected.size());
  const std::string n = std::to_string(falling_bed().size());
  for (std::size_t k = 0; k < grids.size(); ++k) {
    const Element& g = *grids[k];
    char file[64];
    std::snprintf(file, sizeof file, "snapshot-%012lld.h5", static_cast<long long>(expected[k]));
    SCOPED_TRACE(file);
    EXPECT_EQ(g.attributes.at("GridType"), "Uniform");
    ASSERT_EQ(g.all("Time").size(), 1u);
    const double t = std::strtod(g.all("Time")[0]->attributes.at("Value").c_str(), nullptr);
    EXPECT_TRUE(same_bits(t, at_step(expected[k]).time)) << "time does not parse back exactly";
    ASSERT_EQ(g.all("Topology").size(), 1u);
    const Element& topo = *g.all("Topology")[0];
    EXPECT_EQ(topo.attributes.at("TopologyType"), "Polyvertex");
    EXPECT_EQ(topo.attributes.at("NumberOfElements"), n);
    ASSERT_EQ(g.all("Geometry").size(), 1u);
    EXPECT_EQ(g.all("Geometry")[0]->attributes.at("GeometryType"), "XYZ");
    // Every data item points into this step's file, at a dataset of the stated shape and type.
    std::map<std::string, const Element*> items = {{"topology", topo.all("DataItem").at(0)},
                                                   {"geometry", g.all("Geometry")[0]->all("DataItem").at(0)}};
    for (const Element* a : g.all("Attribute")) {
      EXPECT_EQ(a->attributes.at("Center"), "Node");
      items[a->attributes.at("Name")] = a->all("DataItem").at(0);
    }
    const std::map<std::string, std::tuple<std::string, std::string, std::string>> want = {
        {"topology", {"id", "Int", n}},           {"geometry", {"position", "Float", n + " 3"}},
        {"species", {"species", "UChar", n}},     {"radius", {"radius", "Float", n}},
        {"velocity", {"velocity", "Float", n + " 3"}}, {"id", {"id", "Int", n}}};
    ASSERT_EQ(items.size(), want.size());
    for (const auto& [what, spec] : want) {
      ASSERT_TRUE(items.count(what)) << what;
      const Element& item = *items.at(what);
      EXPECT_EQ(item.attributes.at("Format"), "HDF");
      EXPECT_EQ(item.attributes.at("NumberType"), std::get<1>(spec)) << what;
      EXPECT_EQ(item.attributes.at("Dimensions"), std::get<2>(spec)) << what;
      EXPECT_EQ(trimmed(item.text), std::string(file) + ":/particles/all/" + std::get<0>(spec) + "/value") << what;
    }
  }
  // Refreshing with nothing new gives the same text.
  write_xdmf_series(dir_);
  EXPECT_EQ(slurp(dir_ / kXdmfSeriesFile), text);
}

TEST_F(XdmfSeries, EmptyDirectoryGivesAWellFormedEmptySeries) {
  write_xdmf_series(dir_);
  const Element root = parse_xml(slurp(dir_ / kXdmfSeriesFile));
  EXPECT_TRUE(root.all("Domain").at(0)->all("Grid").at(0)->all("Grid").empty());
}

// The worker refreshes the XDMF after every snapshot: with a cache it opens only the new or
// changed files, and writes exactly what a full rebuild writes, also when a snapshot is removed,
// damaged or rewritten.
TEST_F(XdmfSeries, TheCachedRefreshReadsOnlyNewOrChangedSnapshotsAndWritesWhatAFullRebuildWrites) {
  XdmfSeriesCache cache;
  std::vector<std::string> skipped;
  const auto refresh = [&] {
    skipped.clear();
    const uint64_t before = snapshot_files_opened();
    write_xdmf_series(dir_, &skipped, &cache);
    const uint64_t opened = snapshot_files_opened() - before;
    const std::string cached = slurp(dir_ / kXdmfSeriesFile);
    std::vector<std::string> full_skipped;
    write_xdmf_series(dir_, &full_skipped);  // no cache: every snapshot opened
    EXPECT_EQ(cached, slurp(dir_ / kXdmfSeriesFile)) << "the cached refresh differs from a full rebuild";
    EXPECT_EQ(skipped, full_skipped);
    return opened;
  };
  for (int64_t st : {0, 10, 20}) {
    write_snapshot(dir_, at_step(st));
    EXPECT_EQ(refresh(), 1u) << "only the new snapshot is opened (step " << st << ")";
  }
  EXPECT_EQ(refresh(), 0u);
  const auto name = [](int64_t st) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "snapshot-%012lld.h5", static_cast<long long>(st));
    return std::string(buf);
  };
  // Removed: it drops out without any file being opened.
  fs::remove(dir_ / name(10));
  EXPECT_EQ(refresh(), 0u);
  EXPECT_EQ(slurp(dir_ / kXdmfSeriesFile).find(name(10)), std::string::npos);
  // Damaged (truncated, as by a full disk): read again, left out and reported, each time.
  const std::vector<char> bytes = read_bytes(dir_ / name(20));
  write_bytes(dir_ / name(20), std::vector<char>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(bytes.size() / 2)));
  EXPECT_EQ(refresh(), 1u);
  ASSERT_EQ(skipped.size(), 1u);
  EXPECT_NE(skipped[0].find(name(20)), std::string::npos) << skipped[0];
  EXPECT_EQ(slurp(dir_ / kXdmfSeriesFile).find(name(20)), std::string::npos);
  EXPECT_EQ(refresh(), 0u);
  EXPECT_EQ(skipped.size(), 1u) << "an unchanged damaged file is still reported";
  // Rewritten (a resumed run writes a step again, atomically: a new inode) with another time:
  // read again, and the XDMF shows the new content.
  SimulationState again = at_step(20);
  again.time = 0.5;
  write_snapshot(dir_, again);
  EXPECT_EQ(refresh(), 1u);
  EXPECT_TRUE(skipped.empty());
  EXPECT_NE(slurp(dir_ / kXdmfSeriesFile).find("<Time Value=\"0.5\"/>"), std::string::npos);
  // A cache of another directory is not used for this one.
  XdmfSeriesCache other{dir_ / "elsewhere", {{name(0), {}}}};
  const uint64_t before = snapshot_files_opened();
  write_xdmf_series(dir_, nullptr, &other);
  EXPECT_EQ(snapshot_files_opened() - before, 2u);
  EXPECT_EQ(other.dir, dir_);
}
