// HDF5 plumbing shared by the two files that talk to HDF5, checkpoint.cpp and snapshot.cpp:
// error-stack silencing, an owning identifier, the innermost error message, the file-access
// properties, fsync, element types.
// Internal: include it from those two files only (no public header includes hdf5.h).
#pragma once

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <utility>

namespace segwave::hdf5_support {

// Turns HDF5's automatic error printing off; our messages say what went wrong instead.
// Off for the whole process from the first use on, not only around our calls: after a
// failed read of a damaged file, HDF5 1.10 meets an error again while it shuts down at
// exit, and with printing on it then loops and prints "infinite loop closing library".
// A handler someone else installed later is restored after each of our calls.
class QuietHdf5 {
 public:
  QuietHdf5() {
    static const bool silenced = H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr) >= 0;
    (void)silenced;
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5(const QuietHdf5&) = delete;
  QuietHdf5& operator=(const QuietHdf5&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// An HDF5 identifier closed by its own close function.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, -1)), close_(o.close_) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  herr_t close() { return id_ >= 0 ? close_(std::exchange(id_, -1)) : 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

inline herr_t innermost_error(unsigned n, const H5E_error2_t* err, void* out) {
  if (n == 0 && err->desc != nullptr) *static_cast<std::string*>(out) = err->desc;
  return 0;
}

// The most specific message on HDF5's error stack (then clears it), e.g. "truncated file: ...".
inline std::string hdf5_detail() {
  std::string d;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, innermost_error, &d);
  H5Eclear2(H5E_DEFAULT);
  return d.empty() ? std::string() : " (" + d + ")";
}

// File-access properties of both file kinds. Strong close: closing the file closes it now,
// and H5Fclose reports a failed flush. Version 1.8 object formats: readable by HDF5 1.8 and
// later, metadata checksummed. Throws Error(prefix + reason).
template <typename Error>
Handle file_access(const std::string& prefix) {
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  if (!fapl.valid() || H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG) < 0 ||
      H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_V18) < 0)
    throw Error(prefix + "cannot set up HDF5 file access" + hdf5_detail());
  return fapl;
}

// fsync of `path` (a file, or a directory with O_DIRECTORY in `flags`), `what` naming it in
// the message. Throws Error(prefix + reason).
template <typename Error>
void fsync_path(const std::filesystem::path& path, int flags, const std::string& prefix, const char* what) {
  const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  if (fd < 0)
    throw Error(prefix + "cannot open " + what + " " + path.string() + " to fsync: " + std::strerror(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) throw Error(prefix + "fsync of " + what + " failed: " + std::strerror(err));
}

// File type, memory type and class of the element types a checkpoint holds.
template <typename T>
struct Type;
template <>
struct Type<double> {
  static hid_t file() { return H5T_IEEE_F64LE; }
  static hid_t mem() { return H5T_NATIVE_DOUBLE; }
  static constexpr H5T_class_t cls = H5T_FLOAT;
  static constexpr const char* name = "float64";
};
template <>
struct Type<int32_t> {
  static hid_t file() { return H5T_STD_I32LE; }
  static hid_t mem() { return H5T_NATIVE_INT32; }
  static constexpr H5T_class_t cls = H5T_INTEGER;
  static constexpr const char* name = "int32";
};
template <>
struct Type<int64_t> {
  static hid_t file() { return H5T_STD_I64LE; }
  static hid_t mem() { return H5T_NATIVE_INT64; }
  static constexpr H5T_class_t cls = H5T_INTEGER;
  static constexpr const char* name = "int64";
};
template <>
struct Type<uint64_t> {
  static hid_t file() { return H5T_STD_U64LE; }
  static hid_t mem() { return H5T_NATIVE_UINT64; }
  static constexpr H5T_class_t cls = H5T_INTEGER;
  static constexpr const char* name = "uint64";
};
template <>
struct Type<uint8_t> {
  static hid_t file() { return H5T_STD_U8LE; }
  static hid_t mem() { return H5T_NATIVE_UINT8; }
  static constexpr H5T_class_t cls = H5T_INTEGER;
  static constexpr const char* name = "uint8";
};


}  // namespace segwave::hdf5_support
