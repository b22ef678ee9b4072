// Checkpoint files: SimulationState <-> HDF5. The layout (docs/file-formats.md) is written
// down once, in visit_layout(); the writer and the reader walk the same list, and both feed
// the checksum in that order, so the two cannot drift apart.
#include "checkpoint.h"

#include "hdf5_support.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <type_traits>
#include <utility>

#include "hash.h"
#include "observations.h"
#include "params.h"
#include "shared_fs.h"
#include "version.h"

namespace segwave {

namespace fs = std::filesystem;

namespace {

static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");

constexpr const char* kAbortHookVariable = "SEGWAVE_TEST_ABORT_DURING_CHECKPOINT";

// ---------------------------------------------------------------- HDF5 plumbing

using hdf5_support::Handle;
using hdf5_support::hdf5_detail;
using hdf5_support::QuietHdf5;
using hdf5_support::Type;

std::string prefix(const fs::path& path) { return "checkpoint " + path.string() + ": "; }

// Checksum of the restart data: for each item in layout order, its dimensions (uint64 each;
// a string's byte length; nothing for a scalar), then its bytes.
class Checksum {
 public:
  void add(const std::vector<hsize_t>& dims, const void* data, std::size_t bytes) {
    for (hsize_t d : dims) {
      const uint64_t d64 = d;
      h_ = fnv1a(&d64, sizeof d64, h_);
    }
    if (bytes > 0) h_ = fnv1a(data, bytes, h_);
  }
  uint64_t value() const { return h_; }

 private:
  uint64_t h_ = kFnvOffset;
};

// What the file holds besides SimulationState itself.
struct Header {
  int32_t format_version = kCheckpointFormatVersion;
  std::string params_hash, engine_version, git_commit, build_flags;
  std::string params_text;
  RunCost cost;
  int64_t element_step[5] = {};  // H5MD step/time next to each /particles/all/*/value
  double element_time[5] = {};
  // Per observable of the registry: its dataset, its unit (nullptr = none), and for a per-slice
  // one the shape of its matrix (samples x slices; as read, to be checked).
  std::string observable_path[kObservableCount];
  const char* observable_unit[kObservableCount] = {};
  std::size_t matrix_rows[kObservableCount] = {}, matrix_cols[kObservableCount] = {};
  Header() {
    for (std::size_t i = 0; i < kObservableCount; ++i) {
      observable_path[i] = "/observables/" + std::string(kObservables[i].name);
      observable_unit_text[i] = std::string(kObservables[i].unit);
      observable_unit[i] = observable_unit_text[i].empty() ? nullptr : observable_unit_text[i].c_str();
    }
  }
  Header(const Header&) = delete;
  Header& operator=(const Header&) = delete;

 private:
  std::string observable_unit_text[kObservableCount];
};

// The one list of what a checkpoint holds, in checksum order (docs/file-formats.md).
template <typename V, typename S, typename H>
void visit_layout(V& v, S& s, H& h) {
  v.attribute("/segwave", "format_version", h.format_version);
  v.attribute("/segwave", "params_hash", h.params_hash);
  v.attribute("/segwave", "engine_version", h.engine_version);
  v.attribute("/segwave", "git_commit", h.git_commit);
  v.attribute("/segwave", "build_flags", h.build_flags);
  v.attribute("/segwave", "host", h.cost.host);
  v.text("/segwave/params", h.params_text);
  v.scalar("/segwave/step", s.step, nullptr);
  v.scalar("/segwave/time", s.time, "s");
  v.scalar("/segwave/drum_angle", s.drum_angle, "rad");
  v.scalar("/segwave/neighbor_builds", s.neighbor_builds, nullptr);
  v.scalar("/segwave/rng_state", s.rng_state, nullptr);
  v.scalar("/segwave/threads", h.cost.threads, nullptr);
  v.scalar("/segwave/wall_seconds", h.cost.wall_seconds, "s");
  v.scalar("/segwave/settle_wall_seconds", h.cost.settle_wall_seconds, "s");

  v.column("/particles/all/id/value", s.id, nullptr);
  v.column("/particles/all/species/value", s.species, nullptr);
  v.column("/particles/all/radius/value", s.radius, "m");
  v.vectors("/particles/all/position/value", s.position, "m");
  v.vectors("/particles/all/velocity/value", s.velocity, "m s-1");
  const char* elements[5] = {"id", "species", "radius", "position", "velocity"};
  for (int e = 0; e < 5; ++e) {
    const std::string group = std::string("/particles/all/") + elements[e];
    v.scalar((group + "/step").c_str(), h.element_step[e], nullptr);
    v.scalar((group + "/time").c_str(), h.element_time[e], "s");
  }

  v.vectors("/segwave/particles/omega", s.omega, "rad s-1");
  v.vectors("/segwave/particles/force", s.force, "N");
  v.vectors("/segwave/particles/torque", s.torque, "N m");
  v.vectors("/segwave/particles/wall_spring_mantle", s.wall_spring[kMantle], "m");
  v.vectors("/segwave/particles/wall_spring_cap_low", s.wall_spring[kCapLow], "m");
  v.vectors("/segwave/particles/wall_spring_cap_high", s.wall_spring[kCapHigh], "m");
  v.vectors("/segwave/particles/reference_position", s.reference_position, "m");

  // The observation log: step, time, every per-sample observable of the registry in registry
  // order, the slice centres, every per-slice observable (engine/observable_registry.h).
  auto& o = s.observations;
  v.column("/observables/step", o.step, nullptr);
  v.column("/observables/time", o.time, "s");
  for (std::size_t i = 0; i < kObservableCount; ++i)
    if (kObservables[i].shape == ObservableShape::per_sample)
      v.column(h.observable_path[i].c_str(), o.columns[i], h.observable_unit[i]);
  v.column("/observables/slice_z", o.slice_z, "m");
  for (std::size_t i = 0; i < kObservableCount; ++i)
    if (kObservables[i].shape == ObservableShape::per_slice)
      v.matrix(h.observable_path[i].c_str(), o.columns[i], h.matrix_rows[i], h.matrix_cols[i], h.observable_unit[i]);
}

// Counts the items of the layout (for the test-only abort hook).
struct Counter {
  int items = 0;
  template <typename... A>
  void attribute(A&&...) { ++items; }
  template <typename... A>
  void text(A&&...) { ++items; }
  template <typename... A>
  void scalar(A&&...) { ++items; }
  template <typename... A>
  void column(A&&...) { ++items; }
  template <typename... A>
  void vectors(A&&...) { ++items; }
  template <typename... A>
  void matrix(A&&...) { ++items; }
};

// Empty when the per-particle arrays and observation columns have consistent lengths.
std::string inconsistency(const SimulationState& s) {
  const std::size_t n = s.id.size();
  auto exact = [n](const auto& v) { return v.size() == n; };
  auto exact_or_empty = [n](const auto& v) { return v.size() == n || v.empty(); };
  if (!exact(s.species) || !exact(s.radius) || !exact(s.position) || !exact(s.velocity) || !exact(s.omega))
    return "per-particle arrays differ in length (id has " + std::to_string(n) + " entries)";
  if (!exact_or_empty(s.force) || !exact_or_empty(s.torque) || !exact_or_empty(s.reference_position))
    return "force, torque or reference_position has neither 0 nor " + std::to_string(n) + " entries";
  for (const auto& w : s.wall_spring)
    if (!exact_or_empty(w)) return "a wall_spring array has neither 0 nor " + std::to_string(n) + " entries";
  try {
    check_log(s.observations);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return {};
}

// ---------------------------------------------------------------- writing

class Writer {
 public:
  Writer(hid_t file, const fs::path& path, int abort_after)
      : file_(file), path_(path), abort_after_(abort_after), lcpl_(H5Pcreate(H5P_LINK_CREATE), H5Pclose) {
    check(lcpl_.get(), "cannot create a link property list");
    check(H5Pset_create_intermediate_group(lcpl_.get(), 1), "cannot set up intermediate groups");
  }

  uint64_t checksum() const { return sum_.value(); }

  void attribute(const char* object, const char* name, const int32_t& v) {
    Handle obj = open_or_create_group(object);
    write_attribute(obj.get(), name, Type<int32_t>::file(), Type<int32_t>::mem(), &v);
    sum_.add({}, &v, sizeof v);
    done();
  }
  void attribute(const char* object, const char* name, const std::string& v) {
    Handle obj = open_or_create_group(object);
    write_string_attribute(obj.get(), name, v);
    sum_.add({v.size()}, v.data(), v.size());
    done();
  }
  void text(const char* path, const std::string& v) {
    Handle type = string_type(v.size());
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    Handle ds = create_dataset(path, type.get(), space.get());
    const std::string padded = v + '\0';
    check(H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, padded.data()), path);
    sum_.add({v.size()}, v.data(), v.size());
    done();
  }
  template <typename T>
  void scalar(const char* path, const T& v, const char* unit) {
    write_array<T>(path, {}, &v, unit);
  }
  template <typename T>
  void column(const char* path, const std::vector<T>& v, const char* unit) {
    write_array<T>(path, {v.size()}, v.data(), unit);
  }
  void vectors(const char* path, const std::vector<Vec3>& v, const char* unit) {
    write_array<double>(path, {v.size(), 3}, v.empty() ? nullptr : v.front().data(), unit);
  }
  void matrix(const char* path, const std::vector<double>& v, std::size_t rows, std::size_t cols, const char* unit) {
    write_array<double>(path, {rows, cols}, v.data(), unit);
  }

  // Outside the checksum: H5MD metadata.
  void h5md_metadata() {
    Handle h5md = open_or_create_group("/h5md");
    const int32_t version[2] = {1, 1};
    const hsize_t two = 2;
    Handle space(H5Screate_simple(1, &two, nullptr), H5Sclose);
    Handle attr(H5Acreate2(h5md.get(), "version", H5T_STD_I32LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    check(attr.get(), "cannot create /h5md version");
    check(H5Awrite(attr.get(), H5T_NATIVE_INT32, version), "cannot write /h5md version");
    Handle creator = open_or_create_group("/h5md/creator");
    write_string_attribute(creator.get(), "name", "segwave");
    write_string_attribute(creator.get(), "version", engine_version());
    // H5MD's box: three open (non-periodic) directions.
    Handle box = open_or_create_group("/particles/all/box");
    const int32_t dimension = 3;
    write_attribute(box.get(), "dimension", H5T_STD_I32LE, H5T_NATIVE_INT32, &dimension);
    const hsize_t three = 3;
    Handle box_space(H5Screate_simple(1, &three, nullptr), H5Sclose);
    Handle type = string_type(4);
    Handle boundary(H5Acreate2(box.get(), "boundary", type.get(), box_space.get(), H5P_DEFAULT, H5P_DEFAULT),
                    H5Aclose);
    check(boundary.get(), "cannot create /particles/all/box boundary");
    const char names[] = "none\0none\0none";
    check(H5Awrite(boundary.get(), type.get(), names), "cannot write /particles/all/box boundary");
  }

 private:
  void check(long long status, const std::string& what) const {
    if (status < 0) throw CheckpointError(prefix(path_) + "cannot write " + what + hdf5_detail());
  }

  // Fixed-length, NUL-terminated string type holding `length` characters.
  Handle string_type(std::size_t length) const {
    Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
    check(type.get(), "a string type");
    check(H5Tset_size(type.get(), length + 1), "a string type");
    check(H5Tset_strpad(type.get(), H5T_STR_NULLTERM), "a string type");
    return type;
  }

  Handle open_or_create_group(const char* path) {
    const htri_t exists = H5Lexists(file_, path, H5P_DEFAULT);
    if (exists > 0) {
      Handle g(H5Oopen(file_, path, H5P_DEFAULT), H5Oclose);
      check(g.get(), path);
      return g;
    }
    Handle g(H5Gcreate2(file_, path, lcpl_.get(), H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    check(g.get(), path);
    return g;
  }

  Handle create_dataset(const char* path, hid_t type, hid_t space) {
    Handle ds(H5Dcreate2(file_, path, type, space, lcpl_.get(), H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
    check(ds.get(), path);
    return ds;
  }

  void write_attribute(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, const void* v) {
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    Handle attr(H5Acreate2(obj, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    check(attr.get(), std::string("attribute ") + name);
    check(H5Awrite(attr.get(), mem_type, v), std::string("attribute ") + name);
  }

  void write_string_attribute(hid_t obj, const char* name, const std::string& v) {
    Handle type = string_type(v.size());
    const std::string padded = v + '\0';
    write_attribute(obj, name, type.get(), type.get(), padded.data());
  }

  template <typename T>
  void write_array(const char* path, const std::vector<hsize_t>& dims, const T* data, const char* unit) {
    Handle space(dims.empty() ? H5Screate(H5S_SCALAR)
                              : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                 H5Sclose);
    check(space.get(), path);
    Handle ds = create_dataset(path, Type<T>::file(), space.get());
    std::size_t count = 1;
    for (hsize_t d : dims) count *= d;
    if (count > 0) check(H5Dwrite(ds.get(), Type<T>::mem(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data), path);
    if (unit != nullptr) write_string_attribute(ds.get(), "unit", unit);
    sum_.add(dims, data, count * sizeof(T));
    done();
  }

  // Test-only fault hook: die with the temporary file half written (flushed, so that a
  // half-written file really lies on disk).
  void done() {
    if (++written_ == abort_after_) {
      H5Fflush(file_, H5F_SCOPE_GLOBAL);
      std::abort();
    }
  }

  hid_t file_;
  const fs::path& path_;
  int abort_after_;
  int written_ = 0;
  Handle lcpl_;
  Checksum sum_;
};

void fsync_path(const fs::path& path, int flags, const fs::path& report_as, const char* what) {
  hdf5_support::fsync_path<CheckpointError>(path, flags, prefix(report_as), what);
}

// ---------------------------------------------------------------- reading

// Reads the layout through the checked reader (engine/hdf5_support.h: type, rank, shape and
// size of every item checked before it is read) and feeds the checksum as the writer did.
class Reader {
 public:
  Reader(hid_t file, const fs::path& path) : in_(file, prefix(path)) {}

  uint64_t checksum() const { return sum_.value(); }

  [[noreturn]] void fail(const std::string& reason) const { in_.fail(reason); }
  bool exists(const std::string& path) const { return in_.exists(path); }

  void attribute(const char* object, const char* name, int32_t& v) {
    in_.attribute(object, name, &v);
    sum_.add({}, &v, sizeof v);
  }
  // The checksum itself (not summed).
  void attribute(const char* object, const char* name, uint64_t& v) { in_.attribute(object, name, &v); }
  void attribute(const char* object, const char* name, std::string& v) {
    v = in_.string_attribute(object, name);
    sum_.add({v.size()}, v.data(), v.size());
  }
  void text(const char* path, std::string& v) {
    v = in_.string_dataset(path);
    sum_.add({v.size()}, v.data(), v.size());
  }
  template <typename T>
  void scalar(const char* path, T& v, const char*) {
    read_array<T>(path, 0, &v, [](const std::vector<hsize_t>&) { return true; }, "scalar");
  }
  template <typename T>
  void column(const char* path, std::vector<T>& v, const char*) {
    read_array<T>(path, 1, &v, [&](const std::vector<hsize_t>& d) { v.resize(d[0]); return true; },
                  "one-dimensional");
  }
  void vectors(const char* path, std::vector<Vec3>& v, const char*) {
    read_array<double>(path, 2, &v,
                       [&](const std::vector<hsize_t>& d) {
                         if (d[1] != 3) return false;
                         v.resize(d[0]);
                         return true;
                       },
                       "N x 3");
  }
  void matrix(const char* path, std::vector<double>& v, std::size_t& rows, std::size_t& cols, const char*) {
    read_array<double>(path, 2, &v,
                       [&](const std::vector<hsize_t>& d) {
                         rows = d[0];
                         cols = d[1];
                         v.resize(d[0] * d[1]);
                         return true;
                       },
                       "two-dimensional");
  }

 private:
  // Opens `path`, checks its element type, rank and size (at most the file's), lets `shape`
  // check the dimensions and size the destination, then reads.
  template <typename T, typename Dest, typename Shape>
  void read_array(const char* path, int rank, Dest* dest, Shape&& shape, const char* shape_name) {
    Handle ds = in_.open_dataset(path);
    const std::vector<hsize_t> dims = in_.dims<T>(ds.get(), path, rank, shape_name);
    if (!shape(dims)) fail(std::string(path) + " has the wrong shape: expected " + shape_name);
    void* data = nullptr;
    if constexpr (std::is_same_v<Dest, std::vector<Vec3>>) {
      data = dest->empty() ? nullptr : dest->front().data();
    } else if constexpr (std::is_same_v<Dest, T>) {
      data = dest;
    } else {
      data = dest->data();
    }
    in_.read<T>(ds.get(), path, dims, data);
    std::size_t count = 1;
    for (hsize_t d : dims) count *= static_cast<std::size_t>(d);
    sum_.add(dims, data, count * sizeof(T));
  }

  hdf5_support::CheckedReader<CheckpointError> in_;
  Checksum sum_;
};

Handle file_access(const fs::path& path) { return hdf5_support::file_access<CheckpointError>(prefix(path)); }

// ---------------------------------------------------------------- store helpers

constexpr const char* kStorePrefix = "checkpoint-";

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// checkpoint-<digits>.h5 -> step.
bool checkpoint_step(const std::string& name, int64_t& step) {
  const std::string pre = kStorePrefix, suf = ".h5";
  if (name.size() <= pre.size() + suf.size() || name.compare(0, pre.size(), pre) != 0 ||
      name.compare(name.size() - suf.size(), suf.size(), suf) != 0)
    return false;
  const std::string digits = name.substr(pre.size(), name.size() - pre.size() - suf.size());
  if (!all_digits(digits) || digits.size() > 18) return false;
  step = std::stoll(digits);
  return true;
}

// checkpoint-<digits>.h5.tmp-<host>-<pid> (or, as written before, .tmp-<pid>) -> its writer.
std::optional<TemporaryOwner> temporary_of(const std::string& name) {
  const std::size_t at = name.find(".h5.tmp-");
  int64_t step = 0;
  if (at == std::string::npos || !checkpoint_step(name.substr(0, at + 3), step)) return std::nullopt;
  return temporary_owner(name.substr(at + 8));
}

std::vector<std::pair<int64_t, fs::path>> checkpoints_in(const fs::path& dir) {
  std::vector<std::pair<int64_t, fs::path>> found;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    int64_t step = 0;
    if (checkpoint_step(it->path().filename().string(), step)) found.emplace_back(step, it->path());
  }
  std::sort(found.begin(), found.end());
  return found;
}

}  // namespace

// ---------------------------------------------------------------- public API

void write_checkpoint(const fs::path& path, const SimulationState& state, const RunCost& cost) {
  const std::string problem = inconsistency(state);
  if (!problem.empty()) throw CheckpointError(prefix(path) + "cannot write an inconsistent state: " + problem);
  QuietHdf5 quiet;

  Header h;
  h.params_text = canonical_text(state.params);
  h.params_hash = params_hash(state.params);
  h.engine_version = engine_version();
  h.git_commit = engine_git_commit();
  h.build_flags = engine_build_flags();
  h.cost = cost;
  std::fill(std::begin(h.element_step), std::end(h.element_step), state.step);
  std::fill(std::begin(h.element_time), std::end(h.element_time), state.time);
  for (std::size_t i = 0; i < kObservableCount; ++i) {
    h.matrix_rows[i] = state.observations.samples();
    h.matrix_cols[i] = state.observations.slices();
  }

  Counter counter;
  visit_layout(counter, state, h);
  const int abort_after = std::getenv(kAbortHookVariable) != nullptr ? counter.items / 2 : -1;

  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  fs::path tmp = path;
  tmp += temporary_suffix();
  try {
    {
      Handle fapl = file_access(path);
      Handle file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
      if (!file.valid()) throw CheckpointError(prefix(path) + "cannot create " + tmp.string() + hdf5_detail());
      Writer w(file.get(), path, abort_after);
      w.h5md_metadata();
      visit_layout(w, state, h);
      {
        Handle segwave(H5Oopen(file.get(), "/segwave", H5P_DEFAULT), H5Oclose);
        Handle space(H5Screate(H5S_SCALAR), H5Sclose);
        Handle attr(H5Acreate2(segwave.get(), "checksum", H5T_STD_U64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                    H5Aclose);
        const uint64_t sum = w.checksum();
        if (!attr.valid() || H5Awrite(attr.get(), H5T_NATIVE_UINT64, &sum) < 0)
          throw CheckpointError(prefix(path) + "cannot write the checksum" + hdf5_detail());
      }
      if (file.close() < 0) throw CheckpointError(prefix(path) + "cannot close " + tmp.string() + hdf5_detail());
    }
    fsync_path(tmp, O_RDONLY, path, "the new file");
    if (std::rename(tmp.c_str(), path.c_str()) != 0)
      throw CheckpointError(prefix(path) + "cannot rename " + tmp.string() + " into place: " + std::strerror(errno));
    fsync_path(dir, O_RDONLY | O_DIRECTORY, path, "the directory");
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

namespace {
std::atomic<uint64_t> g_files_read{0};
}  // namespace

uint64_t checkpoint_files_read() { return g_files_read.load(std::memory_order_relaxed); }

SimulationState read_checkpoint(const fs::path& path, const std::optional<std::string>& expected_params_hash,
                                CheckpointInfo* info) {
  g_files_read.fetch_add(1, std::memory_order_relaxed);
  std::error_code ec;
  if (!fs::exists(path, ec)) throw CheckpointError(prefix(path) + "no such file");
  if (!fs::is_regular_file(path, ec)) throw CheckpointError(prefix(path) + "not a regular file");
  QuietHdf5 quiet;
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 <= 0) {
    const std::string detail = hdf5_detail();
    throw CheckpointError(prefix(path) + "not an HDF5 file" + (is_hdf5 < 0 ? detail : std::string()));
  }
  Handle fapl = file_access(path);
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose);
  if (!file.valid()) throw CheckpointError(prefix(path) + "cannot open the HDF5 file" + hdf5_detail());
  Reader r(file.get(), path);

  // The version first: another format may lay the rest out differently.
  {
    Reader probe(file.get(), path);
    int32_t version = 0;
    if (!probe.exists("/segwave")) r.fail("no /segwave group: not a segwave checkpoint");
    probe.attribute("/segwave", "format_version", version);
    if (version != kCheckpointFormatVersion)
      throw CheckpointMismatch(prefix(path) + "written in checkpoint format version " + std::to_string(version) +
                               "; this engine (segwave " + engine_version() + ") reads format version " +
                               std::to_string(kCheckpointFormatVersion));
  }

  SimulationState s;
  Header h;
  visit_layout(r, s, h);
  uint64_t stored = 0;
  {
    Reader plain(file.get(), path);
    plain.attribute("/segwave", "checksum", stored);
  }
  if (stored != r.checksum())
    r.fail("checksum mismatch: stored " + hex64(stored) + ", computed " + hex64(r.checksum()));

  const std::string problem = inconsistency(s);
  if (!problem.empty()) r.fail(problem);
  for (std::size_t i = 0; i < kObservableCount; ++i)
    if (kObservables[i].shape == ObservableShape::per_slice &&
        (h.matrix_rows[i] != s.observations.samples() || h.matrix_cols[i] != s.observations.slices()))
      r.fail(h.observable_path[i] + " is not samples x slices");
  for (int e = 0; e < 5; ++e)
    if (h.element_step[e] != s.step || std::memcmp(&h.element_time[e], &s.time, sizeof s.time) != 0)
      r.fail("the step or time of a /particles/all element differs from /segwave/step, /segwave/time");

  try {
    s.params = params_from_canonical_text(h.params_text);
  } catch (const std::exception& e) {
    r.fail(std::string("/segwave/params does not parse: ") + e.what());
  }
  const std::string recomputed = params_hash(s.params);
  if (recomputed != h.params_hash)
    r.fail("stored parameter hash " + h.params_hash + " does not match the hash of its parameters, " + recomputed);
  if (expected_params_hash && *expected_params_hash != h.params_hash)
    throw CheckpointMismatch(prefix(path) + "belongs to another run: its parameter hash is " + h.params_hash +
                             ", this run's is " + *expected_params_hash);
  if (!(h.cost.threads >= 0) || !(h.cost.wall_seconds >= 0) || !std::isfinite(h.cost.wall_seconds) ||
      !(h.cost.settle_wall_seconds >= 0) || !(h.cost.settle_wall_seconds <= h.cost.wall_seconds))
    r.fail("the run's cost (/segwave/threads, wall_seconds, settle_wall_seconds) is not threads >= 0, "
           "0 <= settle_wall_seconds <= wall_seconds < infinity");
  if (info) *info = {h.engine_version, h.git_commit, h.build_flags, h.params_hash, h.cost};
  return s;
}

CheckpointStore::CheckpointStore(fs::path dir, int keep) : dir_(std::move(dir)), keep_(keep) {
  if (keep_ < 1)
    throw std::invalid_argument("CheckpointStore: keep = " + std::to_string(keep_) + " must be at least 1");
}

fs::path CheckpointStore::write(const SimulationState& state, const RunCost& cost) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw CheckpointError("checkpoint directory " + dir_.string() + ": cannot create it: " + ec.message());
  char name[64];
  std::snprintf(name, sizeof name, "checkpoint-%012lld.h5", static_cast<long long>(state.step));
  const fs::path path = dir_ / name;
  write_checkpoint(path, state, cost);

  // The new file is in place: now tidy up. Checkpoints of later steps are left from a state
  // this run no longer follows (damaged ones load_newest skipped): the new one supersedes them.
  // Failures to delete are ignored: housekeeping, not data.
  std::error_code ignored;
  auto found = checkpoints_in(dir_);
  std::erase_if(found, [&](const auto& c) {
    if (c.first <= state.step) return false;
    fs::remove(c.second, ignored);
    return true;
  });
  const std::size_t keep = static_cast<std::size_t>(keep_);
  for (std::size_t i = 0; i + keep < found.size(); ++i) fs::remove(found[i].second, ignored);
  // Temporary files of writers of this host that died (a live process's file is left alone,
  // and so is another host's: its pid says nothing here, and its writer may be alive there).
  std::vector<fs::path> stale;
  std::error_code walk;
  for (fs::directory_iterator it(dir_, walk), end; !walk && it != end; it.increment(walk)) {
    const std::optional<TemporaryOwner> owner = temporary_of(it->path().filename().string());
    if (owner && temporary_is_stale(*owner)) stale.push_back(it->path());
  }
  for (const auto& f : stale) fs::remove(f, ignored);
  return path;
}

std::optional<SimulationState> CheckpointStore::load_newest(const std::string& expected_params_hash,
                                                            std::vector<std::string>& warnings,
                                                            CheckpointInfo* info) const {
  const std::vector<fs::path> files = list();
  for (std::size_t k = files.size(); k-- > 0;) {
    try {
      return read_checkpoint(files[k], expected_params_hash, info);
    } catch (const CheckpointError& e) {
      std::string reason = e.what();
      const std::string pre = prefix(files[k]);
      if (reason.compare(0, pre.size(), pre) == 0) reason.erase(0, pre.size());
      warnings.push_back("checkpoint " + files[k].string() + " is damaged (" + reason + "); " +
                         (k > 0 ? "using the previous one" : "no earlier checkpoint is left"));
    }
  }
  return std::nullopt;
}

std::vector<fs::path> CheckpointStore::list() const {
  std::vector<fs::path> out;
  for (auto& [step, path] : checkpoints_in(dir_)) out.push_back(std::move(path));
  return out;
}

}  // namespace segwave
