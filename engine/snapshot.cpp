// Snapshot files (SimulationState -> light H5MD-style HDF5) and their XDMF series. The layout
// (docs/file-formats.md, "Snapshots") is the list in write_snapshot(); read_snapshot() and
// write_xdmf_series() read the same paths. The HDF5 plumbing follows engine/checkpoint.cpp.
#include "snapshot.h"

#include "hdf5_support.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <utility>

#include "number_text.h"
#include "shared_fs.h"
#include "version.h"

namespace segwave {

namespace fs = std::filesystem;

namespace {

static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");

constexpr const char* kPrefix = "snapshot-";
constexpr const char* kElements[5] = {"id", "species", "radius", "position", "velocity"};

// ---------------------------------------------------------------- HDF5 plumbing

using hdf5_support::Handle;
using hdf5_support::hdf5_detail;
using hdf5_support::QuietHdf5;
using hdf5_support::Type;

std::string prefix(const fs::path& path) { return "snapshot " + path.string() + ": "; }

Handle file_access(const fs::path& path) { return hdf5_support::file_access<SnapshotError>(prefix(path)); }

void fsync_path(const fs::path& path, int flags, const fs::path& report_as, const char* what) {
  hdf5_support::fsync_path<SnapshotError>(path, flags, prefix(report_as), what);
}

// Writes `write_temporary(tmp)` to <path>.tmp-<host>-<pid>, fsyncs it, renames it onto `path` and
// fsyncs the directory; removes the temporary file on failure.
template <typename F>
void replace_atomically(const fs::path& path, F&& write_temporary) {
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  fs::path tmp = path;
  tmp += temporary_suffix();
  try {
    write_temporary(tmp);
    fsync_path(tmp, O_RDONLY, path, "the new file");
    if (std::rename(tmp.c_str(), path.c_str()) != 0)
      throw SnapshotError(prefix(path) + "cannot rename " + tmp.string() + " into place: " + std::strerror(errno));
    fsync_path(dir, O_RDONLY | O_DIRECTORY, path, "the directory");
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

// ---------------------------------------------------------------- writing

class Writer {
 public:
  Writer(hid_t file, const fs::path& path)
      : file_(file),
        path_(path),
        ocpl_(H5Pcreate(H5P_GROUP_CREATE), H5Pclose),
        dcpl_(H5Pcreate(H5P_DATASET_CREATE), H5Pclose) {
    // No modification times in object headers: the same state must give the same bytes.
    check(ocpl_.get(), "a group creation property list");
    check(H5Pset_obj_track_times(ocpl_.get(), 0), "a group creation property list");
    check(dcpl_.get(), "a dataset creation property list");
    check(H5Pset_obj_track_times(dcpl_.get(), 0), "a dataset creation property list");
  }

  // Groups are created explicitly, parents first (no intermediate groups with default times).
  Handle group(const char* path) {
    Handle g(H5Gcreate2(file_, path, H5P_DEFAULT, ocpl_.get(), H5P_DEFAULT), H5Gclose);
    check(g.get(), path);
    return g;
  }

  template <typename T>
  void dataset(const char* path, const std::vector<hsize_t>& dims, const T* data, const char* unit) {
    Handle space(dims.empty() ? H5Screate(H5S_SCALAR)
                              : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                 H5Sclose);
    check(space.get(), path);
    Handle ds(H5Dcreate2(file_, path, Type<T>::file(), space.get(), H5P_DEFAULT, dcpl_.get(), H5P_DEFAULT), H5Dclose);
    check(ds.get(), path);
    std::size_t count = 1;
    for (hsize_t d : dims) count *= d;
    if (count > 0) check(H5Dwrite(ds.get(), Type<T>::mem(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data), path);
    if (unit != nullptr) string_attribute(ds.get(), "unit", unit);
  }

  template <typename T>
  void attribute(hid_t obj, const char* name, const T* v, hsize_t n = 0) {
    Handle space(n == 0 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &n, nullptr), H5Sclose);
    Handle attr(H5Acreate2(obj, name, Type<T>::file(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    check(attr.get(), std::string("attribute ") + name);
    check(H5Awrite(attr.get(), Type<T>::mem(), v), std::string("attribute ") + name);
  }

  // Fixed-length, NUL-terminated strings (`count` of them, each at most `length` characters).
  void string_attribute(hid_t obj, const char* name, const std::string& v) {
    strings(obj, name, v.c_str(), v.size(), 0);
  }
  void strings(hid_t obj, const char* name, const char* packed, std::size_t length, hsize_t count) {
    Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
    check(type.get(), "a string type");
    check(H5Tset_size(type.get(), length + 1), "a string type");
    check(H5Tset_strpad(type.get(), H5T_STR_NULLTERM), "a string type");
    Handle space(count == 0 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &count, nullptr), H5Sclose);
    Handle attr(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    check(attr.get(), std::string("attribute ") + name);
    check(H5Awrite(attr.get(), type.get(), packed), std::string("attribute ") + name);
  }

 private:
  void check(long long status, const std::string& what) const {
    if (status < 0) throw SnapshotError(prefix(path_) + "cannot write " + what + hdf5_detail());
  }

  hid_t file_;
  const fs::path& path_;
  Handle ocpl_, dcpl_;
};

void write_layout(Writer& w, const SimulationState& s) {
  const int32_t h5md_version[2] = {1, 1};
  {
    Handle h5md = w.group("/h5md");
    w.attribute(h5md.get(), "version", h5md_version, 2);
    Handle creator = w.group("/h5md/creator");
    w.string_attribute(creator.get(), "name", "segwave");
    w.string_attribute(creator.get(), "version", engine_version());
  }
  w.group("/particles");
  w.group("/particles/all");
  {
    Handle box = w.group("/particles/all/box");
    const int32_t dimension = 3;
    w.attribute(box.get(), "dimension", &dimension);
    w.strings(box.get(), "boundary", "none\0none\0none", 4, 3);
  }
  for (const char* e : kElements) w.group((std::string("/particles/all/") + e).c_str());
  const hsize_t n = s.size();
  w.dataset("/particles/all/id/value", {n}, s.id.data(), nullptr);
  w.dataset("/particles/all/species/value", {n}, s.species.data(), nullptr);
  w.dataset("/particles/all/radius/value", {n}, s.radius.data(), "m");
  w.dataset("/particles/all/position/value", {n, 3}, s.position.empty() ? nullptr : s.position.front().data(), "m");
  w.dataset("/particles/all/velocity/value", {n, 3}, s.velocity.empty() ? nullptr : s.velocity.front().data(),
            "m s-1");
  for (const char* e : kElements) {
    const std::string g = std::string("/particles/all/") + e;
    w.dataset((g + "/step").c_str(), {}, &s.step, nullptr);
    w.dataset((g + "/time").c_str(), {}, &s.time, "s");
  }

  Handle seg = w.group("/segwave");
  const int32_t version = kSnapshotFormatVersion;
  w.attribute(seg.get(), "snapshot_format_version", &version);
  w.string_attribute(seg.get(), "params_hash", params_hash(s.params));
  w.string_attribute(seg.get(), "engine_version", engine_version());
  w.string_attribute(seg.get(), "git_commit", engine_git_commit());
  w.attribute(seg.get(), "step", &s.step);
  w.attribute(seg.get(), "time", &s.time);
  w.attribute(seg.get(), "drum_angle", &s.drum_angle);
  const DrumParams& d = s.params.drum;
  w.attribute(seg.get(), "drum_radius", &d.radius);
  w.attribute(seg.get(), "drum_length", &d.length);
  w.attribute(seg.get(), "drum_omega", &d.omega);
  w.attribute(seg.get(), "gravity", &d.gravity);
  const SpeciesParams* sp = s.params.scene.species;
  const double diameter[kNumSpecies] = {sp[kSmall].diameter, sp[kLarge].diameter};
  const double density[kNumSpecies] = {sp[kSmall].density, sp[kLarge].density};
  w.attribute(seg.get(), "species_diameter", diameter, kNumSpecies);
  w.attribute(seg.get(), "species_density", density, kNumSpecies);
}

// Empty when the snapshot's arrays are consistent and `id` is a permutation of 0..N-1 (the
// XDMF uses it as the Polyvertex connectivity: every particle exactly once).
std::string inconsistency(const SimulationState& s) {
  const std::size_t n = s.id.size();
  if (s.species.size() != n || s.radius.size() != n || s.position.size() != n || s.velocity.size() != n)
    return "per-particle arrays differ in length (id has " + std::to_string(n) + " entries)";
  std::vector<bool> seen(n, false);
  for (int32_t i : s.id) {
    if (i < 0 || static_cast<std::size_t>(i) >= n || seen[static_cast<std::size_t>(i)])
      return "id is not a permutation of 0..N-1 (entry " + std::to_string(i) + ")";
    seen[static_cast<std::size_t>(i)] = true;
  }
  return {};
}

// ---------------------------------------------------------------- reading

// The checked reader (engine/hdf5_support.h): type, rank, shape and size of every item checked
// before it is read.
class Reader {
 public:
  Reader(hid_t file, const fs::path& path) : in_(file, prefix(path)) {}

  [[noreturn]] void fail(const std::string& reason) const { in_.fail(reason); }

  // Scalar (n == 0) or one-dimensional [n] attribute of `object`.
  template <typename T>
  void attribute(const char* object, const char* name, T* v, hsize_t n = 0) const {
    in_.attribute(object, name, v, n);
  }

  std::string string_attribute(const char* object, const char* name) const {
    return in_.string_attribute(object, name);
  }

  // Dimensions of dataset `path` after checking its element type, rank and size.
  template <typename T>
  std::vector<hsize_t> dims(const char* path, int rank) const {
    Handle ds = in_.open_dataset(path);
    return in_.dims<T>(ds.get(), path, rank, rank == 1 ? "[N]" : "[N, 3]");
  }

  // Reads dataset `path` of `rank` whose leading dimension is the particle count `n` (and the
  // second, for rank 2, is 3).
  template <typename T>
  void read(const char* path, int rank, std::size_t n, void* dest) const {
    Handle ds = in_.open_dataset(path);
    const std::vector<hsize_t> d = in_.dims<T>(ds.get(), path, rank, rank == 1 ? "[N]" : "[N, 3]");
    if (d[0] != n || (rank == 2 && d[1] != 3))
      fail(std::string(path) + " has the wrong shape: expected [" + std::to_string(n) + (rank == 2 ? ", 3]" : "]"));
    in_.read<T>(ds.get(), path, d, dest);
  }

 private:
  hdf5_support::CheckedReader<SnapshotError> in_;
};

std::atomic<uint64_t> g_files_opened{0};

// Opens a snapshot for reading, with a clear message for a missing or non-HDF5 file.
Handle open_snapshot(const fs::path& path) {
  g_files_opened.fetch_add(1, std::memory_order_relaxed);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw SnapshotError(prefix(path) + "no such file");
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 <= 0) {
    const std::string detail = hdf5_detail();
    throw SnapshotError(prefix(path) + "not an HDF5 file" + (is_hdf5 < 0 ? detail : std::string()));
  }
  Handle fapl = file_access(path);
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose);
  if (!file.valid()) throw SnapshotError(prefix(path) + "cannot open the HDF5 file" + hdf5_detail());
  return file;
}

// What the XDMF needs of one snapshot: its time and particle count, after checking that every
// dataset the XDMF points to has the expected type and shape.
struct SeriesEntry {
  std::string name;
  int64_t step = 0;
  double time = 0;
  hsize_t n = 0;
};

SeriesEntry series_entry(const fs::path& path) {
  Handle file = open_snapshot(path);
  Reader r(file.get(), path);
  SeriesEntry e;
  e.name = path.filename().string();
  r.attribute("/segwave", "step", &e.step);
  r.attribute("/segwave", "time", &e.time);
  const std::vector<hsize_t> position = r.dims<double>("/particles/all/position/value", 2);
  e.n = position[0];
  const bool ok = position[1] == 3 && r.dims<double>("/particles/all/velocity/value", 2) == position &&
                  r.dims<double>("/particles/all/radius/value", 1)[0] == e.n &&
                  r.dims<uint8_t>("/particles/all/species/value", 1)[0] == e.n &&
                  r.dims<int32_t>("/particles/all/id/value", 1)[0] == e.n;
  if (!ok) r.fail("per-particle datasets differ in shape");
  return e;
}

std::string xdmf_text(const std::vector<SeriesEntry>& entries) {
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
       "<Xdmf Version=\"3.0\">\n"
       "  <Domain>\n"
       "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const SeriesEntry& e : entries) {
    const std::string n = std::to_string(e.n);
    const auto item = [&](const char* dims, const char* type, int precision, const char* element) {
      x << "          <DataItem Dimensions=\"" << dims << "\" NumberType=\"" << type << "\" Precision=\"" << precision
        << "\" Format=\"HDF\">" << e.name << ":/particles/all/" << element << "/value</DataItem>\n";
    };
    const std::string n3 = n + " 3";
    x << "      <Grid Name=\"step " << e.step << "\" GridType=\"Uniform\">\n"
      << "        <Time Value=\"" << text17(e.time)  /* reads back to the snapshot's time */ << "\"/>\n"
      // One vertex cell per particle; id is a permutation of 0..N-1, so it lists every row once.
      << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\" NodesPerElement=\"1\">\n";
    item(n.c_str(), "Int", 4, "id");
    x << "        </Topology>\n"
      << "        <Geometry GeometryType=\"XYZ\">\n";
    item(n3.c_str(), "Float", 8, "position");
    x << "        </Geometry>\n";
    const auto attribute = [&](const char* name, const char* kind, const std::string& dims, const char* type,
                               int precision) {
      x << "        <Attribute Name=\"" << name << "\" AttributeType=\"" << kind << "\" Center=\"Node\">\n";
      item(dims.c_str(), type, precision, name);
      x << "        </Attribute>\n";
    };
    attribute("species", "Scalar", n, "UChar", 1);
    attribute("radius", "Scalar", n, "Float", 8);
    attribute("velocity", "Vector", n3, "Float", 8);
    attribute("id", "Scalar", n, "Int", 4);
    x << "      </Grid>\n";
  }
  x << "    </Grid>\n"
       "  </Domain>\n"
       "</Xdmf>\n";
  return x.str();
}

bool snapshot_step(const std::string& name, int64_t& step) {
  const std::string pre = kPrefix, suf = ".h5";
  if (name.size() <= pre.size() + suf.size() || name.compare(0, pre.size(), pre) != 0 ||
      name.compare(name.size() - suf.size(), suf.size(), suf) != 0)
    return false;
  const std::string digits = name.substr(pre.size(), name.size() - pre.size() - suf.size());
  if (digits.size() > 18 || !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return false;
  step = std::stoll(digits);
  return true;
}

}  // namespace

// ---------------------------------------------------------------- public API

fs::path write_snapshot(const fs::path& dir, const SimulationState& s) {
  const std::string problem = inconsistency(s);
  char name[64];
  std::snprintf(name, sizeof name, "%s%012lld.h5", kPrefix, static_cast<long long>(s.step));
  const fs::path path = dir / name;
  if (!problem.empty()) throw SnapshotError(prefix(path) + "cannot write an inconsistent state: " + problem);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw SnapshotError("snapshot directory " + dir.string() + ": cannot create it: " + ec.message());
  QuietHdf5 quiet;
  replace_atomically(path, [&](const fs::path& tmp) {
    Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
    if (!fcpl.valid() || H5Pset_obj_track_times(fcpl.get(), 0) < 0)
      throw SnapshotError(prefix(path) + "cannot set up HDF5 file creation" + hdf5_detail());
    Handle fapl = file_access(path);
    Handle file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()), H5Fclose);
    if (!file.valid()) throw SnapshotError(prefix(path) + "cannot create " + tmp.string() + hdf5_detail());
    Writer w(file.get(), path);
    write_layout(w, s);
    if (file.close() < 0) throw SnapshotError(prefix(path) + "cannot close " + tmp.string() + hdf5_detail());
  });
  return path;
}

Snapshot read_snapshot(const fs::path& path) {
  QuietHdf5 quiet;
  Handle file = open_snapshot(path);
  Reader r(file.get(), path);
  Snapshot s;
  int32_t version = 0;
  r.attribute("/segwave", "snapshot_format_version", &version);
  if (version != kSnapshotFormatVersion)
    r.fail("written in snapshot format version " + std::to_string(version) + "; this engine reads version " +
           std::to_string(kSnapshotFormatVersion));
  s.params_hash = r.string_attribute("/segwave", "params_hash");
  s.engine_version = r.string_attribute("/segwave", "engine_version");
  s.git_commit = r.string_attribute("/segwave", "git_commit");
  r.attribute("/segwave", "step", &s.step);
  r.attribute("/segwave", "time", &s.time);
  r.attribute("/segwave", "drum_angle", &s.drum_angle);
  r.attribute("/segwave", "drum_radius", &s.drum.radius);
  r.attribute("/segwave", "drum_length", &s.drum.length);
  r.attribute("/segwave", "drum_omega", &s.drum.omega);
  r.attribute("/segwave", "gravity", &s.drum.gravity);
  r.attribute("/segwave", "species_diameter", s.species_diameter, kNumSpecies);
  r.attribute("/segwave", "species_density", s.species_density, kNumSpecies);

  const std::size_t n = r.dims<int32_t>("/particles/all/id/value", 1)[0];
  s.id.resize(n);
  s.species.resize(n);
  s.radius.resize(n);
  s.position.resize(n);
  s.velocity.resize(n);
  r.read<int32_t>("/particles/all/id/value", 1, n, s.id.data());
  r.read<uint8_t>("/particles/all/species/value", 1, n, s.species.data());
  r.read<double>("/particles/all/radius/value", 1, n, s.radius.data());
  r.read<double>("/particles/all/position/value", 2, n, n > 0 ? s.position.front().data() : nullptr);
  r.read<double>("/particles/all/velocity/value", 2, n, n > 0 ? s.velocity.front().data() : nullptr);
  return s;
}

std::vector<fs::path> list_snapshots(const fs::path& dir) {
  std::vector<std::pair<int64_t, fs::path>> found;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    int64_t step = 0;
    if (snapshot_step(it->path().filename().string(), step)) found.emplace_back(step, it->path());
  }
  std::sort(found.begin(), found.end());
  std::vector<fs::path> out;
  for (auto& [step, path] : found) out.push_back(std::move(path));
  return out;
}

uint64_t snapshot_files_opened() { return g_files_opened.load(std::memory_order_relaxed); }

void write_xdmf_series(const fs::path& dir, std::vector<std::string>* skipped, XdmfSeriesCache* cache) {
  QuietHdf5 quiet;
  XdmfSeriesCache scratch;
  XdmfSeriesCache& known = cache ? *cache : scratch;
  if (known.dir != dir) known = XdmfSeriesCache{dir, {}};
  std::map<std::string, XdmfSeriesCache::Entry> now;  // only the files there now: removed ones drop out
  std::vector<SeriesEntry> entries;
  for (const fs::path& p : list_snapshots(dir)) {
    const std::string name = p.filename().string();
    // The stamp before the read: a file replaced while it is read is read again next time.
    const std::optional<FileStamp> stamp = file_stamp(p);
    const auto it = known.files.find(name);
    XdmfSeriesCache::Entry e;
    if (stamp && it != known.files.end() && it->second.stamp == *stamp) {
      e = it->second;
    } else {
      try {
        const SeriesEntry read = series_entry(p);
        e.step = read.step;
        e.time = read.time;
        e.particles = read.n;
      } catch (const SnapshotError& error) {
        e.error = error.what();
      }
      if (stamp) e.stamp = *stamp;
    }
    if (e.error.empty())
      entries.push_back({name, e.step, e.time, static_cast<hsize_t>(e.particles)});
    else if (skipped)
      skipped->push_back(e.error + "; left out of " + kXdmfSeriesFile);
    if (stamp) now.emplace(name, std::move(e));
  }
  known.files = std::move(now);
  const std::string text = xdmf_text(entries);
  replace_atomically(dir / kXdmfSeriesFile, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (!out) throw SnapshotError(prefix(dir / kXdmfSeriesFile) + "cannot write " + tmp.string());
  });
}

}  // namespace segwave
