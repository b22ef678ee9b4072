// HDF5 plumbing shared by the two files that talk to HDF5, checkpoint.cpp and snapshot.cpp:
// error-stack silencing, an owning identifier, the innermost error message, the file-access
// properties, fsync, element types, and the one checked reader of attributes and datasets.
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
#include <vector>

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

// Longest string a reader accepts (an attribute or a text dataset): segwave writes none longer
// than a few kilobytes (the canonical parameter text); a longer declared size is a damaged or
// foreign file, never an allocation.
inline constexpr std::size_t kMaxStringBytes = 64 * 1024;

// "float64", "int32", "uint8", "string of 17 bytes", "variable-length string", "compound", ...
inline std::string describe_type(hid_t type) {
  if (type < 0) return "an unreadable type";
  const std::size_t size = H5Tget_size(type);
  switch (H5Tget_class(type)) {
    case H5T_INTEGER:
      return (H5Tget_sign(type) == H5T_SGN_NONE ? "uint" : "int") + std::to_string(8 * size);
    case H5T_FLOAT: return "float" + std::to_string(8 * size);
    case H5T_STRING:
      return H5Tis_variable_str(type) > 0 ? std::string("variable-length string")
                                          : "string of " + std::to_string(size) + " bytes";
    case H5T_TIME: return "time";
    case H5T_BITFIELD: return "bitfield";
    case H5T_OPAQUE: return "opaque";
    case H5T_COMPOUND: return "compound";
    case H5T_REFERENCE: return "reference";
    case H5T_ENUM: return "enum";
    case H5T_VLEN: return "variable-length sequence";
    case H5T_ARRAY: return "array type";
    default: return "an unknown type";
  }
}

// "scalar", "[100]", "[311, 3]", "null (no elements)".
inline std::string describe_space(hid_t space) {
  switch (H5Sget_simple_extent_type(space)) {
    case H5S_SCALAR: return "scalar";
    case H5S_NULL: return "null (no elements)";
    case H5S_SIMPLE: break;
    default: return "an unreadable dataspace";
  }
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0 || rank > H5S_MAX_RANK) return "an unreadable dataspace";
  hsize_t dims[H5S_MAX_RANK] = {};
  H5Sget_simple_extent_dims(space, dims, nullptr);
  std::string out = "[";
  for (int i = 0; i < rank; ++i) out += (i ? ", " : "") + std::to_string(dims[i]);
  return out + "]";
}

// Whether `type` is T's class and size (and signedness, for integers): H5Aread/H5Dread then
// convert at most the byte order, never the amount of memory written.
template <typename T>
bool is_type(hid_t type) {
  if (type < 0 || H5Tget_class(type) != Type<T>::cls || H5Tget_size(type) != sizeof(T)) return false;
  return Type<T>::cls != H5T_INTEGER || H5Tget_sign(type) == H5Tget_sign(Type<T>::mem());
}

// The checked half of reading an HDF5 file: before any H5Aread or H5Dread, the item's type class,
// element size, rank and dimensions are compared with what the caller expects, strings are
// fixed-length, scalar and at most kMaxStringBytes, every array fits into the file and keeps its
// data in it, contiguous (no chunks, external raw data or virtual mappings), so that
// a damaged or hostile file can make a read fail but never write past a buffer or allocate more
// than the file holds. Every object on a path must be a hard link of the file (no soft or
// external links: the data of another file or another item is not this item). Failures throw
// Error(prefix + reason), the reason naming the item, what the file has and what was expected.
template <typename Error>
class CheckedReader {
 public:
  CheckedReader(hid_t file, std::string prefix) : file_(file), prefix_(std::move(prefix)) {
    hsize_t size = 0;
    if (H5Fget_filesize(file_, &size) < 0) fail("cannot get the file size" + hdf5_detail());
    file_size_ = size;
  }

  [[noreturn]] void fail(const std::string& reason) const { throw Error(prefix_ + reason); }

  // Whether `path` exists, every component of it a hard link.
  bool exists(const std::string& path) const {
    std::size_t at = 0;
    while (at != std::string::npos) {
      at = path.find('/', at + 1);
      const std::string part = path.substr(0, at);
      const htri_t e = H5Lexists(file_, part.c_str(), H5P_DEFAULT);
      if (e < 0) fail("cannot look up " + part + hdf5_detail());
      if (e == 0) return false;
      H5L_info_t info{};
      if (H5Lget_info(file_, part.c_str(), &info, H5P_DEFAULT) < 0) fail("cannot look up " + part + hdf5_detail());
      if (info.type != H5L_TYPE_HARD)
        fail(part + " is a " + (info.type == H5L_TYPE_SOFT ? "soft" : "external") +
             " link; a segwave file holds its items itself");
    }
    return true;
  }

  Handle open_attribute(const char* object, const char* name) const {
    if (!exists(object)) fail(std::string("missing group ") + object);
    Handle obj(H5Oopen(file_, object, H5P_DEFAULT), H5Oclose);
    if (!obj.valid()) fail(std::string("cannot open ") + object + hdf5_detail());
    const htri_t e = H5Aexists(obj.get(), name);
    if (e < 0) fail(std::string("cannot look up attribute ") + object + " " + name + hdf5_detail());
    if (e == 0) fail(std::string("missing attribute ") + name + " of " + object);
    Handle attr(H5Aopen(obj.get(), name, H5P_DEFAULT), H5Aclose);
    if (!attr.valid()) fail(std::string("cannot open attribute ") + object + " " + name + hdf5_detail());
    return attr;
  }

  Handle open_dataset(const char* path) const {
    if (!exists(path)) fail(std::string("missing dataset ") + path);
    Handle ds(H5Dopen2(file_, path, H5P_DEFAULT), H5Dclose);
    if (!ds.valid()) fail(std::string("cannot open dataset ") + path + hdf5_detail());
    return ds;
  }

  // Attribute `name` of `object`: a T scalar (n == 0) or a one-dimensional T [n] into v[0..n).
  template <typename T>
  void attribute(const char* object, const char* name, T* v, hsize_t n = 0) const {
    Handle attr = open_attribute(object, name);
    Handle type(H5Aget_type(attr.get()), H5Tclose);
    Handle space(H5Aget_space(attr.get()), H5Sclose);
    const std::string expected = std::string(Type<T>::name) + (n == 0 ? " scalar" : " [" + std::to_string(n) + "]");
    if (!type.valid() || !space.valid() || !is_type<T>(type.get()) || !has_shape(space.get(), n))
      fail(std::string("attribute ") + object + " " + name + " is " + describe(type.get(), space.get()) +
           "; expected " + expected);
    if (H5Aread(attr.get(), Type<T>::mem(), v) < 0)
      fail(std::string("cannot read attribute ") + object + " " + name + hdf5_detail());
  }

  // A fixed-length string attribute, scalar, at most kMaxStringBytes; read up to its first NUL.
  std::string string_attribute(const char* object, const char* name) const {
    Handle attr = open_attribute(object, name);
    Handle type(H5Aget_type(attr.get()), H5Tclose);
    Handle space(H5Aget_space(attr.get()), H5Sclose);
    const std::string what = std::string("attribute ") + object + " " + name;
    const std::size_t size = string_size(type.get(), space.get(), what);
    std::string buf(size, '\0');
    if (H5Aread(attr.get(), type.get(), buf.data()) < 0) fail("cannot read " + what + hdf5_detail());
    return buf.c_str();
  }

  // A fixed-length string dataset, scalar, at most kMaxStringBytes; read up to its first NUL.
  std::string string_dataset(const char* path) const {
    Handle ds = open_dataset(path);
    Handle type(H5Dget_type(ds.get()), H5Tclose);
    Handle space(H5Dget_space(ds.get()), H5Sclose);
    const std::size_t size = string_size(type.get(), space.get(), path);
    check_storage(ds.get(), path);
    std::string buf(size, '\0');
    if (H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0)
      fail(std::string("cannot read ") + path + hdf5_detail());
    return buf.c_str();
  }

  // Dimensions of dataset `ds` (at `path`) after checking that its elements are T, its rank is
  // `rank` (0: scalar) and that its T elements would fit into the file; `expected` says what
  // the caller expects ("N x 3"), for the message.
  template <typename T>
  std::vector<hsize_t> dims(hid_t ds, const char* path, int rank, const std::string& expected) const {
    Handle type(H5Dget_type(ds), H5Tclose);
    Handle space(H5Dget_space(ds), H5Sclose);
    const auto wrong = [&] {
      fail(std::string(path) + " is " + describe(type.get(), space.get()) + "; expected " + Type<T>::name + " " +
           expected);
    };
    if (!type.valid() || !space.valid() || !is_type<T>(type.get())) wrong();
    check_storage(ds, path);
    const H5S_class_t cls = H5Sget_simple_extent_type(space.get());
    if (rank == 0 ? cls != H5S_SCALAR : (cls != H5S_SIMPLE || H5Sget_simple_extent_ndims(space.get()) != rank)) wrong();
    std::vector<hsize_t> d(static_cast<std::size_t>(rank));
    if (rank > 0 && H5Sget_simple_extent_dims(space.get(), d.data(), nullptr) != rank) wrong();
    // Element by element, so that the product cannot overflow: count * sizeof(T) <= file size.
    uint64_t bytes = sizeof(T);
    for (hsize_t x : d) {
      if (x != 0 && bytes > file_size_ / x)
        fail(std::string(path) + " is " + describe(type.get(), space.get()) + ", larger than the file (" +
             std::to_string(file_size_) + " bytes)");
      bytes *= x;
    }
    if (bytes > file_size_)
      fail(std::string(path) + " is larger than the file (" + std::to_string(file_size_) + " bytes)");
    return d;
  }

  // Reads dataset `ds` whole into `dest`, which holds the product of `d` elements of T (from dims()).
  template <typename T>
  void read(hid_t ds, const char* path, const std::vector<hsize_t>& d, void* dest) const {
    std::size_t count = 1;
    for (hsize_t x : d) count *= static_cast<std::size_t>(x);
    if (count > 0 && H5Dread(ds, Type<T>::mem(), H5S_ALL, H5S_ALL, H5P_DEFAULT, dest) < 0)
      fail(std::string("cannot read ") + path + hdf5_detail());
  }

  uint64_t file_size() const { return file_size_; }

 private:
  // A dataset's data lies in this file as segwave writes it: contiguous (or compact), no
  // external raw-data files and no virtual mapping (both read other files), no chunks (whose
  // declared size, not the dataset's, sets what HDF5 allocates, and whose filters inflate).
  void check_storage(hid_t ds, const char* path) const {
    Handle dcpl(H5Dget_create_plist(ds), H5Pclose);
    const H5D_layout_t layout = dcpl.valid() ? H5Pget_layout(dcpl.get()) : H5D_LAYOUT_ERROR;
    if (layout != H5D_CONTIGUOUS && layout != H5D_COMPACT)
      fail(std::string(path) + " is stored " +
           (layout == H5D_CHUNKED   ? "in chunks"
            : layout == H5D_VIRTUAL ? "as a virtual dataset"
                                    : "in an unknown layout") +
           "; segwave files hold contiguous datasets");
    if (H5Pget_external_count(dcpl.get()) != 0)
      fail(std::string(path) + " keeps its data in external files; segwave files hold their data themselves");
  }

  static bool has_shape(hid_t space, hsize_t n) {
    if (n == 0) return H5Sget_simple_extent_type(space) == H5S_SCALAR;
    hsize_t dim = 0;
    return H5Sget_simple_extent_type(space) == H5S_SIMPLE && H5Sget_simple_extent_ndims(space) == 1 &&
           H5Sget_simple_extent_dims(space, &dim, nullptr) == 1 && dim == n;
  }

  static std::string describe(hid_t type, hid_t space) {
    return describe_type(type) + " " + (space < 0 ? std::string("of an unreadable dataspace") : describe_space(space));
  }

  std::size_t string_size(hid_t type, hid_t space, const std::string& what) const {
    const bool fixed = type >= 0 && H5Tget_class(type) == H5T_STRING && H5Tis_variable_str(type) == 0;
    const std::size_t size = fixed ? H5Tget_size(type) : 0;
    if (!fixed || space < 0 || H5Sget_simple_extent_type(space) != H5S_SCALAR || size == 0 || size > kMaxStringBytes)
      fail(what + " is " + describe(type, space) + "; expected a fixed-length string scalar of at most " +
           std::to_string(kMaxStringBytes) + " bytes");
    return size;
  }

  hid_t file_;
  std::string prefix_;
  uint64_t file_size_ = 0;
};

}  // namespace segwave::hdf5_support
