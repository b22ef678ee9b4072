// Hostile checkpoints: every dataset and attribute of a valid checkpoint replaced by one of
// another type, rank, shape or size (huge declared dimensions, long and many strings, links),
// truncations at many offsets and seeded random bit flips. Each read is a CheckpointError (or,
// for a foreign format version, a CheckpointMismatch) naming the file, and where an item is to
// blame, the item; or, for an item the reader never reads, exactly the state written. Never a
// crash, a hang or a sanitizer report (this binary also runs under ASan and UBSan).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "checkpoint.h"
#include "corpus.h"
#include "hdf5_edit.h"
#include "tiny_state.h"

using namespace segwave;
using namespace segwave::hostile;

namespace {

class HostileCheckpoint : public Scratch {
 protected:
  void SetUp() override {
    Scratch::SetUp();
    valid_ = dir_ / "valid.h5";
    write_checkpoint(valid_, tiny_state(), {"host", 1, 2.0, 1.0});
    bytes_ = read_bytes(valid_);
    file_ = dir_ / "damaged.h5";
  }

  // The outcome of reading the damaged file: "" when it read back exactly the valid state,
  // else the error message. Fails the test on any other outcome.
  std::string outcome(const fs::path& file) {
    try {
      const SimulationState r = read_checkpoint(file);
      if (state_hash(r) != state_hash(tiny_state()) || canonical_text(r.params) != canonical_text(tiny_state().params))
        ADD_FAILURE() << "a damaged file read back as another state";
      return "";
    } catch (const CheckpointError& e) {
      EXPECT_TRUE(has(e.what(), file.string())) << "the message does not name the file: " << e.what();
      return e.what();
    } catch (const CheckpointMismatch& e) {
      EXPECT_TRUE(has(e.what(), file.string())) << "the message does not name the file: " << e.what();
      return e.what();
    }
  }

  fs::path valid_, file_;
  std::vector<char> bytes_;
};

// Items the reader does not read: H5MD metadata and unit attributes (outside the checksum).
bool never_read(const Item& item) {
  return item.object.rfind("/h5md", 0) == 0 || item.object == "/particles/all/box" || item.name == "unit";
}

// The replacements of the corpus: other classes, sizes, ranks, shapes, huge dimensions, too
// many and too long strings, a null and an empty dataspace, a compound type.
struct Corpus {
  std::vector<Replacement> list;
  std::vector<hid_t> owned;
  Corpus() {
    const hid_t s17 = string_type(17), s100k = string_type(100 * 1024), vstr = string_type(0, true);
    const hid_t compound = H5Tcreate(H5T_COMPOUND, 16);
    H5Tinsert(compound, "a", 0, H5T_NATIVE_DOUBLE);
    H5Tinsert(compound, "b", 8, H5T_NATIVE_INT64);
    owned = {s17, s100k, vstr, compound};
    list = {
        {"float64 scalar", H5T_IEEE_F64LE, {}},
        {"int32 scalar", H5T_STD_I32LE, {}},
        {"uint32 scalar", H5T_STD_U32LE, {}},
        {"int16 scalar", H5T_STD_I16LE, {}},
        {"uint64 [100]", H5T_STD_U64LE, {100}},
        {"float64 [5, 7]", H5T_IEEE_F64LE, {5, 7}},
        {"float64 [3, 3, 3]", H5T_IEEE_F64LE, {3, 3, 3}},
        {"uint8 [0]", H5T_STD_U8LE, {0}},
        {"float64 null dataspace", H5T_IEEE_F64LE, {}, true},
        {"string of 17 bytes [2000]", s17, {2000}},
        {"string of 17 bytes scalar", s17, {}},
        {"string of 100 KiB scalar", s100k, {}},
        {"variable-length string scalar", vstr, {}},
        {"compound scalar", compound, {}},
        // Declared far larger than the file, storage never allocated (datasets only).
        {"int64 [2^40], unallocated", H5T_STD_I64LE, {hsize_t{1} << 40}, false, false},
        {"float64 [2^30, 3], unallocated", H5T_IEEE_F64LE, {hsize_t{1} << 30, 3}, false, false},
        {"string of 100 KiB [2^20], unallocated", s100k, {hsize_t{1} << 20}, false, false},
    };
  }
  const Replacement& find(const std::string& what) const {
    for (const Replacement& r : list)
      if (r.what == what) return r;
    throw std::logic_error("no replacement " + what);
  }
  ~Corpus() {
    for (hid_t t : owned) H5Tclose(t);
  }
};

}  // namespace

// Issue 14, defect 1: a 100-element checksum attribute made `study reindex` segfault.
TEST_F(HostileCheckpoint, ChecksumAttributeOfAHundredElementsIsAnErrorNamingIt) {
  write_bytes(file_, bytes_);
  replace_item(file_, {"/segwave", "checksum"}, {"uint64 [100]", H5T_STD_U64LE, {100}});
  const std::string why = outcome(file_);
  EXPECT_TRUE(has(why, "checksum")) << why;
  EXPECT_TRUE(has(why, "expected uint64 scalar")) << why;
}

// Issue 14, defect 1: a 2,000-element params_hash attribute gave "free(): invalid next size".
TEST_F(HostileCheckpoint, ParamsHashOfTwoThousandStringsIsAnErrorNamingIt) {
  write_bytes(file_, bytes_);
  const hid_t s17 = string_type(17);
  replace_item(file_, {"/segwave", "params_hash"}, {"string [2000]", s17, {2000}});
  H5Tclose(s17);
  const std::string why = outcome(file_);
  EXPECT_TRUE(has(why, "params_hash")) << why;
  EXPECT_TRUE(has(why, "scalar")) << why;
}

TEST_F(HostileCheckpoint, EveryItemOfAnotherTypeShapeOrSizeIsAnErrorNamingIt) {
  const Corpus corpus;
  const std::vector<Item> items = items_of(valid_);
  ASSERT_GT(items.size(), 60u) << "the walk must find every dataset and attribute";
  ASSERT_EQ(std::count_if(items.begin(), items.end(),
                          [](const Item& i) { return i.object == "/segwave" && i.name == "checksum"; }),
            1)
      << "the walk lists the attributes of groups too";
  int errors = 0, harmless = 0;
  std::size_t index = 0;
  for (const Item& item : items) {
    // Every item removed, and half of the replacements (alternating from item to item, so that
    // each replacement meets every kind of item): the whole product is twice the time for
    // little more (this test also runs under the sanitizers).
    ++index;
    std::vector<const Replacement*> cases{nullptr};  // nullptr: the item removed
    for (std::size_t j = 0; j < corpus.list.size(); ++j) {
      const Replacement& r = corpus.list[j];
      if ((index + j) % 2 == 0 && (r.write_data || !item.is_attribute())) cases.push_back(&r);
    }
    // Of what the reader does not read, a sample is enough: removed, many strings, a long one.
    if (never_read(item)) cases = {nullptr, &corpus.find("string of 17 bytes [2000]"), &corpus.find("string of 100 KiB scalar")};
    for (const Replacement* r : cases) {
      if (r && same_as_original(valid_, item, *r)) continue;
      SCOPED_TRACE(item.label() + " -> " + (r ? r->what : std::string("removed")));
      write_bytes(file_, bytes_);
      if (r) {
        replace_item(file_, item, *r);
      } else {
        remove_item(file_, item);
      }
      const std::string why = outcome(file_);
      if (never_read(item)) {
        EXPECT_EQ(why, "") << "an item outside the restart data made the file unreadable";
        ++harmless;
      } else if (r && same_as_original(valid_, item, *r, /*type_only=*/true)) {
        // Well formed, of other dimensions or length (a per-slice matrix of other rows and
        // columns, another string): data that differs, which the checksum is there to catch.
        EXPECT_TRUE(has(why, item.named_as()) || has(why, "checksum mismatch")) << why;
        ++errors;
      } else {
        EXPECT_TRUE(has(why, item.named_as())) << "the message does not name the item: " << why;
        ++errors;
      }
    }
  }
  std::printf("%d damaged items refused naming the item, %d outside the restart data\n", errors, harmless);
}

TEST_F(HostileCheckpoint, LinksInPlaceOfDatasetsAreRefused) {
  fs::copy_file(valid_, dir_ / "other.h5");
  for (const std::string& path : {std::string("/segwave/step"), std::string("/particles/all/position/value"),
                                  std::string("/segwave/params")}) {
    SCOPED_TRACE(path);
    write_bytes(file_, bytes_);
    replace_by_soft_link(file_, {path, ""}, "/segwave/neighbor_builds");
    EXPECT_TRUE(has(outcome(file_), path));
    // An external link to the same item of an intact file: still not this file's data.
    write_bytes(file_, bytes_);
    replace_by_external_link(file_, {path, ""}, dir_ / "other.h5", path);
    EXPECT_TRUE(has(outcome(file_), path));
  }
}

// The same values stored otherwise: in another file (external raw data: the reader must not read
// other files), in deflated chunks (whose sizes and filters are the file's to declare).
TEST_F(HostileCheckpoint, DatasetsStoredInChunksOrOutsideTheFileAreRefused) {
  for (const std::string& path : {std::string("/particles/all/position/value"), std::string("/observables/time")}) {
    SCOPED_TRACE(path);
    write_bytes(file_, bytes_);
    restore_as(file_, path, Storage::chunked, {});
    const std::string why = outcome(file_);
    EXPECT_TRUE(has(why, path + " is stored in chunks")) << why;
  }
  for (const std::string& path : {std::string("/particles/all/position/value"), std::string("/segwave/params")}) {
    SCOPED_TRACE(path);
    write_bytes(file_, bytes_);
    restore_as(file_, path, Storage::external, dir_ / "raw.bin");
    const std::string why = outcome(file_);
    EXPECT_TRUE(has(why, path + " keeps its data in external files")) << why;
  }
}

TEST_F(HostileCheckpoint, TruncationAtManyOffsetsIsAnError) {
  for (const std::size_t n : truncation_lengths(bytes_.size(), 600, 200)) {
    SCOPED_TRACE("truncated to " + std::to_string(n) + " of " + std::to_string(bytes_.size()) + " bytes");
    write_bytes(file_, std::vector<char>(bytes_.begin(), bytes_.begin() + static_cast<std::ptrdiff_t>(n)));
    EXPECT_NE(outcome(file_), "");
  }
}

TEST_F(HostileCheckpoint, RandomBitFlipsAreDetectedOrHarmless) {
  int detected = 0, harmless = 0;
  // Anywhere in the file, and many more in the first 4 KiB (superblock, root group, headers).
  for (const auto& [seed, region] : {std::pair<uint64_t, std::size_t>{14, 0}, {1414, 4096}}) {
    for (const Flipped& f : bit_flips(bytes_, 300, seed, 4, region)) {
      SCOPED_TRACE(f.where);
      write_bytes(file_, f.bytes);
      (outcome(file_).empty() ? harmless : detected) += 1;
    }
  }
  EXPECT_GT(detected, 300);
  std::printf("600 damaged files: %d detected, %d flips outside the restart data\n", detected, harmless);
}

// A malformed newest checkpoint is skipped like a damaged one: the run resumes from the previous.
TEST_F(HostileCheckpoint, StoreFallsBackToThePreviousCheckpointPastAMalformedNewest) {
  CheckpointStore store(dir_ / "run");
  SimulationState older = tiny_state();
  const fs::path first = store.write(older);
  SimulationState newer = older;
  newer.step += 1;
  const fs::path second = store.write(newer);
  replace_item(second, {"/segwave", "checksum"}, {"uint64 [100]", H5T_STD_U64LE, {100}});
  std::vector<std::string> warnings;
  const auto loaded = store.load_newest(params_hash(older.params), warnings);
  ASSERT_TRUE(loaded.has_value());
  EXPECT_EQ(loaded->step, older.step);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_TRUE(has(warnings[0], second.string())) << warnings[0];
  EXPECT_TRUE(has(warnings[0], "checksum")) << warnings[0];
  EXPECT_TRUE(has(warnings[0], "using the previous one")) << warnings[0];
}
