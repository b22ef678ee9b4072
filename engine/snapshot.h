// Snapshots for looking at: positions, velocities, radii, species and ids of one step in a
// light HDF5 file (H5MD-style), and an XDMF sidecar that lists a directory's snapshots as one
// time series, so that ParaView (or VisIt) opens the whole run directly. Not a checkpoint:
// nothing here is needed to resume a run. Layout in docs/file-formats.md ("Snapshots").
// hdf5.h stays inside snapshot.cpp.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "params.h"
#include "shared_fs.h"
#include "state.h"

namespace segwave {

inline constexpr int kSnapshotFormatVersion = 1;
inline constexpr const char* kXdmfSeriesFile = "snapshots.xdmf";

// A snapshot that cannot be written or read; the message names the file and what is wrong.
class SnapshotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Writes dir/snapshot-<step, 12 digits>.h5 atomically (temporary file, fsync, rename, fsync of
// the directory), creating `dir` if needed. Deterministic: the same state gives the same bytes,
// so writing a step again (after a resume) replaces the file with identical content.
// Returns the file's path.
std::filesystem::path write_snapshot(const std::filesystem::path& dir, const SimulationState& s);

// What write_xdmf_series read of each snapshot of one directory, by file name, with the file's
// stamp (device, inode, size, mtime) when it was read: a later call with the same cache opens
// only the snapshots that are new or whose stamp changed (a worker rewrites the XDMF after every
// snapshot; without it each call would open every snapshot so far).
struct XdmfSeriesCache {
  struct Entry {
    FileStamp stamp;
    int64_t step = 0;
    double time = 0;       // [s]
    uint64_t particles = 0;
    std::string error;     // why the file was left out ("" = it is listed)
  };
  std::filesystem::path dir;  // the directory the entries are of (another directory starts afresh)
  std::map<std::string, Entry> files;
};

// (Re)writes dir/snapshots.xdmf atomically: every readable snapshot-*.h5 of `dir` in step order,
// as an XDMF 3 temporal collection of Polyvertex grids with the attributes species, radius,
// velocity and id. An unreadable snapshot is left out and, if `skipped` is given, reported there.
// With `cache`, unchanged snapshots are not opened again; the file written is the same.
void write_xdmf_series(const std::filesystem::path& dir, std::vector<std::string>* skipped = nullptr,
                       XdmfSeriesCache* cache = nullptr);

// How many snapshot files this process has opened to read (read_snapshot, write_xdmf_series):
// lets tests see that an unchanged snapshot is not read again.
uint64_t snapshot_files_opened();

// The snapshot files of `dir` (snapshot-<digits>.h5), in step order; temporary files excluded.
std::vector<std::filesystem::path> list_snapshots(const std::filesystem::path& dir);

// A snapshot read back. SI units; rows in the particle order of the state that was written.
struct Snapshot {
  int64_t step = 0;
  double time = 0.0;        // [s]
  double drum_angle = 0.0;  // [rad]
  DrumParams drum;
  double species_diameter[kNumSpecies] = {};  // [m]
  double species_density[kNumSpecies] = {};   // [kg/m^3]
  std::string params_hash, engine_version, git_commit;
  std::vector<int32_t> id;
  std::vector<uint8_t> species;
  std::vector<double> radius;
  std::vector<Vec3> position, velocity;
};

// Reads and checks a snapshot file (types and shapes). Throws SnapshotError.
Snapshot read_snapshot(const std::filesystem::path& path);

}  // namespace segwave
