// The observable registry (engine/observable_registry.h): well formed, and documented exactly
// as it is in docs/observables.md (the table between the "registry" markers).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "observable_registry.h"

using namespace segwave;

namespace {

namespace fs = std::filesystem;
const fs::path kRepo = fs::path(__FILE__).parent_path().parent_path().parent_path();

bool is_identifier(std::string_view s) {
  if (s.empty() || !(s[0] >= 'a' && s[0] <= 'z')) return false;
  for (const char c : s)
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  return true;
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t") - a + 1);
}

// "`name`" -> "name"; "–" (no value) -> "".
std::string cell(const std::string& raw) {
  std::string s = trim(raw);
  if (s == "–" || s == "-") return "";
  if (s.size() >= 2 && s.front() == '`' && s.back() == '`') s = s.substr(1, s.size() - 2);
  return s;
}

// The table rows between <!-- registry begin --> and <!-- registry end -->, header and rule
// skipped, each split at '|'.
std::vector<std::vector<std::string>> documented_rows() {
  std::ifstream in(kRepo / "docs" / "observables.md");
  std::string line;
  bool inside = false;
  std::vector<std::vector<std::string>> rows;
  int row = 0;
  while (std::getline(in, line)) {
    if (line.find("<!-- registry begin -->") != std::string::npos) {
      inside = true;
      continue;
    }
    if (line.find("<!-- registry end -->") != std::string::npos) break;
    if (!inside || line.empty() || line[0] != '|') continue;
    if (row++ < 2) continue;  // header, rule
    std::vector<std::string> cells;
    std::stringstream ss(line.substr(1));
    std::string part;
    while (std::getline(ss, part, '|')) cells.push_back(cell(part));
    rows.push_back(cells);
  }
  return rows;
}

}  // namespace

TEST(Registry, NamesAreUniqueIdentifiersAndEveryEntryHasAComputeFunction) {
  std::set<std::string_view> names, plateaus, fronts;
  for (const ObservableSpec& o : kObservables) {
    EXPECT_TRUE(is_identifier(o.name)) << o.name;  // a dataset, an SQL column, a CSV header
    EXPECT_TRUE(names.insert(o.name).second) << "duplicate " << o.name;
    EXPECT_NE(o.compute, nullptr) << o.name;
    EXPECT_FALSE(o.doc.empty()) << o.name;
    EXPECT_EQ(o.doc.find('|'), std::string_view::npos) << o.name << ": a '|' would split the docs table";
    if (!o.plateau.empty()) {
      EXPECT_EQ(o.shape, ObservableShape::per_sample) << o.name << ": only per-sample observables have a plateau";
      EXPECT_TRUE(is_identifier(o.plateau)) << o.plateau;
      EXPECT_TRUE(plateaus.insert(o.plateau).second) << "duplicate plateau " << o.plateau;
    }
    if (!o.front_column.empty()) {
      EXPECT_EQ(o.shape, ObservableShape::per_sample) << o.name;
      EXPECT_TRUE(fronts.insert(o.front_column).second) << "duplicate front column " << o.front_column;
    }
  }
  // Not clashing with the fixed columns of the tables and queries.
  for (const char* fixed : {"step", "time", "slice_z", "t", "z", "idx", "run_key", "replica", "sample_idx", "slice_idx"})
    EXPECT_EQ(names.count(fixed), 0u) << fixed;
  EXPECT_EQ(find_observable("q_mean"), obs("q_mean").index);
  EXPECT_EQ(find_observable("no such thing"), kObservableCount);
}

TEST(Registry, SchemaOneColumnsComeFirstInTheirOrderAndQInfLeadsThePlateaus) {
  const std::vector<std::string_view> schema1 = {"kinetic_energy", "max_overlap", "contacts_per_particle",
                                                 "wall_contacts_per_particle", "angle_of_repose", "q_mean", "front",
                                                 "penetration"};
  for (std::size_t i = 0; i < schema1.size(); ++i) EXPECT_EQ(kObservables[i].name, schema1[i]);
  for (const ObservableSpec& o : kObservables) {
    if (o.plateau.empty()) continue;
    EXPECT_EQ(o.name, "q_mean");  // the first plateau observable: fig2's q_inf, q_inf_stderr
    break;
  }
  EXPECT_EQ(kObservables[obs("q_mean").index].plateau, "q_inf");
  EXPECT_EQ(kObservables[obs("front").index].front_column, "z_front");
}

TEST(Registry, DocsTableListsEveryObservableAsRegistered) {
  const auto rows = documented_rows();
  ASSERT_FALSE(rows.empty()) << "no table between <!-- registry begin --> and <!-- registry end --> in "
                                "docs/observables.md";
  ASSERT_EQ(rows.size(), kObservableCount) << "docs/observables.md lists " << rows.size()
                                           << " observables, the registry has " << kObservableCount;
  for (std::size_t i = 0; i < kObservableCount; ++i) {
    const ObservableSpec& o = kObservables[i];
    const auto& r = rows[i];
    ASSERT_EQ(r.size(), 6u) << "row " << i << " of the docs table: | name | shape | unit | summary | front query | meaning |";
    EXPECT_EQ(r[0], o.name) << "row " << i;
    EXPECT_EQ(r[1], o.shape == ObservableShape::per_sample ? "per sample" : "per slice") << o.name;
    EXPECT_EQ(r[2], o.unit) << o.name;
    EXPECT_EQ(r[3], o.plateau) << o.name;
    EXPECT_EQ(r[4], o.front_column) << o.name;
    EXPECT_EQ(r[5], o.doc) << o.name;
  }
}
