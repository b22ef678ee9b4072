// Hostile snapshots: the corpus of the checkpoint tests (every item replaced by one of another
// type, rank, shape or size, links, truncations, seeded bit flips) against read_snapshot and
// the XDMF series writer. Each is a SnapshotError naming the file (and the item to blame), a
// snapshot left out of the series with that message, or, for an item the readers do not read,
// the snapshot as written. Never a crash, a huge allocation or a sanitizer report.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>

#include "corpus.h"
#include "hdf5_edit.h"
#include "snapshot.h"
#include "tiny_state.h"

using namespace segwave;
using namespace segwave::hostile;

namespace {

bool same(const Snapshot& a, const Snapshot& b) {
  const auto bits = [](const auto& x, const auto& y) {
    return x.size() == y.size() && (x.empty() || std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) == 0);
  };
  return a.step == b.step && std::memcmp(&a.time, &b.time, sizeof a.time) == 0 && a.params_hash == b.params_hash &&
         a.engine_version == b.engine_version && a.git_commit == b.git_commit && bits(a.id, b.id) &&
         bits(a.species, b.species) && bits(a.radius, b.radius) && bits(a.position, b.position) &&
         bits(a.velocity, b.velocity) &&
         std::memcmp(a.species_diameter, b.species_diameter, sizeof a.species_diameter) == 0 &&
         std::memcmp(a.species_density, b.species_density, sizeof a.species_density) == 0;
}

class HostileSnapshot : public Scratch {
 protected:
  void SetUp() override {
    Scratch::SetUp();
    valid_ = write_snapshot(dir_ / "valid", tiny_state());
    bytes_ = read_bytes(valid_);
    expected_ = read_snapshot(valid_);
    series_ = dir_ / "series";
    fs::create_directories(series_);
    file_ = series_ / valid_.filename();
  }

  // "" when the damaged file read back as written (and is listed in the series), else the
  // error message (and the series leaves it out, saying so). Fails the test otherwise.
  std::string outcome() {
    std::string why;
    try {
      if (!same(read_snapshot(file_), expected_)) ADD_FAILURE() << "a damaged snapshot read back as another";
    } catch (const SnapshotError& e) {
      why = e.what();
      EXPECT_TRUE(has(why, file_.string())) << "the message does not name the file: " << why;
    }
    std::vector<std::string> skipped;
    try {
      write_xdmf_series(series_, &skipped);
    } catch (const SnapshotError& e) {
      ADD_FAILURE() << "the series writer gave up on a damaged snapshot: " << e.what();
    }
    // The series reads less than read_snapshot: a file it lists may still fail read_snapshot.
    if (why.empty()) {
      EXPECT_TRUE(skipped.empty()) << skipped[0];
    }
    for (const std::string& s : skipped) EXPECT_TRUE(has(s, file_.string())) << s;
    return why;
  }

  fs::path valid_, series_, file_;
  std::vector<char> bytes_;
  Snapshot expected_;
};

// What read_snapshot reads: the /segwave attributes and the five value datasets.
bool read_by_the_reader(const Item& item) {
  if (item.is_attribute()) return item.object == "/segwave";
  return item.object.size() > 6 && item.object.compare(item.object.size() - 6, 6, "/value") == 0;
}

}  // namespace

TEST_F(HostileSnapshot, EveryItemOfAnotherTypeShapeOrSizeIsAnErrorNamingIt) {
  const hid_t s17 = string_type(17), s100k = string_type(100 * 1024), vstr = string_type(0, true);
  const std::vector<Replacement> corpus = {
      {"float64 scalar", H5T_IEEE_F64LE, {}},
      {"int16 scalar", H5T_STD_I16LE, {}},
      {"uint64 [100]", H5T_STD_U64LE, {100}},
      {"float64 [5, 7]", H5T_IEEE_F64LE, {5, 7}},
      {"float64 null dataspace", H5T_IEEE_F64LE, {}, true},
      {"string of 17 bytes [2000]", s17, {2000}},
      {"string of 100 KiB scalar", s100k, {}},
      {"variable-length string scalar", vstr, {}},
      {"int32 [2^40], unallocated", H5T_STD_I32LE, {hsize_t{1} << 40}, false, false},
      {"float64 [2^33, 3], unallocated", H5T_IEEE_F64LE, {hsize_t{1} << 33, 3}, false, false},
  };
  int errors = 0, harmless = 0;
  for (const Item& item : items_of(valid_)) {
    std::vector<const Replacement*> cases{nullptr};
    for (const Replacement& r : corpus)
      if (r.write_data || !item.is_attribute()) cases.push_back(&r);
    for (const Replacement* r : cases) {
      if (r && same_as_original(valid_, item, *r)) continue;
      SCOPED_TRACE(item.label() + " -> " + (r ? r->what : std::string("removed")));
      write_bytes(file_, bytes_);
      if (r) {
        replace_item(file_, item, *r);
      } else {
        remove_item(file_, item);
      }
      const std::string why = outcome();
      if (read_by_the_reader(item)) {
        EXPECT_TRUE(has(why, item.named_as())) << "the message does not name the item: " << why;
        ++errors;
      } else {
        EXPECT_EQ(why, "") << "an item the reader does not read made the file unreadable";
        ++harmless;
      }
    }
  }
  H5Tclose(s17);
  H5Tclose(s100k);
  H5Tclose(vstr);
  EXPECT_GT(errors, 100);
  std::printf("%d damaged items refused naming the item, %d not read\n", errors, harmless);
}

// A per-particle count declared far beyond the file (the storage never written) must be refused
// before anything is allocated for it.
TEST_F(HostileSnapshot, HugeParticleCountIsRefusedWithoutAllocatingIt) {
  for (const char* path : {"/particles/all/id/value", "/particles/all/position/value"}) {
    SCOPED_TRACE(path);
    write_bytes(file_, bytes_);
    const bool vectors = std::strstr(path, "position") != nullptr;
    replace_item(file_, {path, ""},
                 {"huge", vectors ? H5T_IEEE_F64LE : H5T_STD_I32LE,
                  vectors ? std::vector<hsize_t>{hsize_t{1} << 36, 3} : std::vector<hsize_t>{hsize_t{1} << 36}, false,
                  false});
    const std::string why = outcome();
    EXPECT_TRUE(has(why, path)) << why;
    EXPECT_TRUE(has(why, "larger than the file")) << why;
  }
}

TEST_F(HostileSnapshot, LinksInPlaceOfDatasetsAreRefused) {
  write_bytes(file_, bytes_);
  replace_by_soft_link(file_, {"/particles/all/radius/value", ""}, "/particles/all/id/step");
  EXPECT_TRUE(has(outcome(), "/particles/all/radius/value"));
  write_bytes(file_, bytes_);
  replace_by_external_link(file_, {"/particles/all/position/value", ""}, valid_, "/particles/all/position/value");
  EXPECT_TRUE(has(outcome(), "/particles/all/position/value"));
}

TEST_F(HostileSnapshot, TruncationAtManyOffsetsIsAnError) {
  for (const std::size_t n : truncation_lengths(bytes_.size(), 600, 200)) {
    SCOPED_TRACE("truncated to " + std::to_string(n) + " of " + std::to_string(bytes_.size()) + " bytes");
    write_bytes(file_, std::vector<char>(bytes_.begin(), bytes_.begin() + static_cast<std::ptrdiff_t>(n)));
    EXPECT_NE(outcome(), "");
  }
}

// Snapshots carry no checksum: a flip in the particle data reads back as other data. What must
// hold is that every flip gives a snapshot or a SnapshotError naming the file, nothing else.
TEST_F(HostileSnapshot, RandomBitFlipsGiveASnapshotOrAnError) {
  int errors = 0, read = 0;
  for (const auto& [seed, region] : {std::pair<uint64_t, std::size_t>{7, 0}, {707, 4096}}) {
    for (const Flipped& f : bit_flips(bytes_, 250, seed, 4, region)) {
      SCOPED_TRACE(f.where);
      write_bytes(file_, f.bytes);
      try {
        read_snapshot(file_);
        ++read;
      } catch (const SnapshotError& e) {
        EXPECT_TRUE(has(e.what(), file_.string())) << e.what();
        ++errors;
      }
      std::vector<std::string> skipped;
      EXPECT_NO_THROW(write_xdmf_series(series_, &skipped));
    }
  }
  EXPECT_GT(errors, 100);
  std::printf("500 damaged snapshots: %d refused, %d read\n", errors, read);
}
