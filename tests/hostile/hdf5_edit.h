// HDF5 surgery for the hostile-file tests: list every dataset and attribute of a file, and
// replace one of them by an item of another type, shape or size (or a link, or nothing), through
// the HDF5 C API, so that the corpus is made inside the test binary.
#pragma once

#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace segwave::hostile {

// One item of an HDF5 file: a dataset (`name` empty) or an attribute `name` of object `object`.
struct Item {
  std::string object, name;
  bool is_attribute() const { return !name.empty(); }
  std::string label() const { return is_attribute() ? "attribute " + object + " " + name : "dataset " + object; }
  // The word a reader's message must contain to name this item.
  std::string named_as() const { return is_attribute() ? name : object; }
};

// What an item is replaced by.
struct Replacement {
  std::string what;          // for the trace: "float64 [100]", ...
  hid_t type = -1;           // owned by the caller (a predefined type or a copied one)
  std::vector<hsize_t> dims; // empty: scalar
  bool null_space = false;   // H5S_NULL
  bool write_data = true;    // false: a dataset whose storage is never allocated (attributes always written)
};

class H5Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline void h5_check(long long status, const std::string& what) {
  if (status < 0) throw H5Error("HDF5 surgery failed: " + what);
}

// An identifier closed at scope exit.
class Id {
 public:
  Id(hid_t id, herr_t (*close)(hid_t), const std::string& what) : id_(id), close_(close) { h5_check(id, what); }
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  ~Id() { close_(id_); }
  hid_t get() const { return id_; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

inline void quiet_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

namespace detail {
struct Walk {
  hid_t file;
  std::vector<Item>* out;
};
inline herr_t on_attribute(hid_t, const char* name, const H5A_info_t*, void* data) {
  auto* w = static_cast<std::pair<std::string, std::vector<Item>*>*>(data);
  w->second->push_back({w->first, name});
  return 0;
}
inline void attributes_of(hid_t file, const std::string& object, std::vector<Item>& out) {
  Id obj(H5Oopen(file, object.c_str(), H5P_DEFAULT), H5Oclose, "open " + object);
  std::pair<std::string, std::vector<Item>*> data{object, &out};
  hsize_t at = 0;
  h5_check(H5Aiterate2(obj.get(), H5_INDEX_NAME, H5_ITER_INC, &at, on_attribute, &data), "attributes of " + object);
}
inline herr_t on_object(hid_t, const char* name, const H5O_info_t* info, void* data) {
  auto* w = static_cast<Walk*>(data);
  const std::string path = std::string(name) == "." ? "/" : "/" + std::string(name);
  if (info->type == H5O_TYPE_DATASET) w->out->push_back({path, ""});
  attributes_of(w->file, path, *w->out);
  return 0;
}
}  // namespace detail

// Every dataset and attribute of the file, in name order.
inline std::vector<Item> items_of(const std::filesystem::path& file) {
  quiet_hdf5();
  Id f(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "open " + file.string());
  std::vector<Item> out;
  detail::Walk w{f.get(), &out};
  h5_check(H5Ovisit(f.get(), H5_INDEX_NAME, H5_ITER_INC, detail::on_object, &w
#if H5_VERSION_GE(1, 12, 0)
                    , H5O_INFO_BASIC
#endif
                    ),
           "visit " + file.string());
  return out;
}

// Element count of a replacement (1 for a scalar, 0 for a null dataspace).
inline hsize_t element_count(const Replacement& r) {
  if (r.null_space) return 0;
  hsize_t n = 1;
  for (hsize_t d : r.dims) n *= d;
  return n;
}

// Removes `item` (a dataset's link, or an attribute).
inline void remove_item(const std::filesystem::path& file, const Item& item) {
  quiet_hdf5();
  Id f(H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose, "open " + file.string());
  if (item.is_attribute()) {
    Id obj(H5Oopen(f.get(), item.object.c_str(), H5P_DEFAULT), H5Oclose, "open " + item.object);
    h5_check(H5Adelete(obj.get(), item.name.c_str()), "delete " + item.label());
  } else {
    h5_check(H5Ldelete(f.get(), item.object.c_str(), H5P_DEFAULT), "delete " + item.label());
  }
}

// Replaces `item` by a new one of type, shape and size `r`, filled with the bytes 0x41 ('A').
inline void replace_item(const std::filesystem::path& file, const Item& item, const Replacement& r) {
  remove_item(file, item);
  Id f(H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose, "open " + file.string());
  Id space(r.null_space ? H5Screate(H5S_NULL)
           : r.dims.empty() ? H5Screate(H5S_SCALAR)
                            : H5Screate_simple(static_cast<int>(r.dims.size()), r.dims.data(), nullptr),
           H5Sclose, "dataspace");
  const bool written = r.write_data || item.is_attribute();
  const std::size_t bytes = !written ? 0
                            : static_cast<std::size_t>(element_count(r)) *
                                  (H5Tis_variable_str(r.type) > 0 ? sizeof(char*) : H5Tget_size(r.type));
  std::vector<char> data(bytes, 'A');
  std::vector<const char*> strings;
  if (H5Tis_variable_str(r.type) > 0) {
    strings.assign(static_cast<std::size_t>(element_count(r)), "variable-length text");
    std::memcpy(data.data(), strings.data(), bytes);
  }
  if (item.is_attribute()) {
    Id obj(H5Oopen(f.get(), item.object.c_str(), H5P_DEFAULT), H5Oclose, "open " + item.object);
    Id attr(H5Acreate2(obj.get(), item.name.c_str(), r.type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
            "create " + item.label());
    if (bytes > 0) h5_check(H5Awrite(attr.get(), r.type, data.data()), "write " + item.label());
  } else {
    Id ds(H5Dcreate2(f.get(), item.object.c_str(), r.type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
          H5Dclose, "create " + item.label());
    if (bytes > 0)
      h5_check(H5Dwrite(ds.get(), r.type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), "write " + item.label());
  }
}

// Replaces dataset `item` by a soft link to `target` (another dataset of the file).
inline void replace_by_soft_link(const std::filesystem::path& file, const Item& item, const std::string& target) {
  remove_item(file, item);
  Id f(H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose, "open " + file.string());
  h5_check(H5Lcreate_soft(target.c_str(), f.get(), item.object.c_str(), H5P_DEFAULT, H5P_DEFAULT),
           "soft link " + item.label());
}

// Replaces dataset `item` by an external link to `path` in `other`.
inline void replace_by_external_link(const std::filesystem::path& file, const Item& item,
                                     const std::filesystem::path& other, const std::string& path) {
  remove_item(file, item);
  Id f(H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose, "open " + file.string());
  h5_check(H5Lcreate_external(other.c_str(), path.c_str(), f.get(), item.object.c_str(), H5P_DEFAULT, H5P_DEFAULT),
           "external link " + item.label());
}

// Whether `r` has the type and shape `item` already has (then it is no damage); with
// `type_only`, the type (any fixed-length string for a string) and rank: a well-formed item of
// other dimensions or length.
inline bool same_as_original(const std::filesystem::path& file, const Item& item, const Replacement& r,
                             bool type_only = false) {
  Id f(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "open");
  hid_t type = -1, space = -1;
  hid_t obj = -1;
  if (item.is_attribute()) {
    Id o(H5Oopen(f.get(), item.object.c_str(), H5P_DEFAULT), H5Oclose, "open");
    obj = H5Aopen(o.get(), item.name.c_str(), H5P_DEFAULT);
    type = H5Aget_type(obj);
    space = H5Aget_space(obj);
    H5Aclose(obj);
  } else {
    obj = H5Dopen2(f.get(), item.object.c_str(), H5P_DEFAULT);
    type = H5Dget_type(obj);
    space = H5Dget_space(obj);
    H5Dclose(obj);
  }
  const bool strings = H5Tget_class(type) == H5T_STRING && H5Tget_class(r.type) == H5T_STRING &&
                       H5Tis_variable_str(type) == H5Tis_variable_str(r.type);
  bool same = (H5Tequal(type, r.type) > 0 || (type_only && strings)) && !r.null_space;
  const int rank = H5Sget_simple_extent_ndims(space);
  if (type_only) {
    same = same && (H5Sget_simple_extent_type(space) == H5S_SCALAR ? r.dims.empty()
                                                                   : rank == static_cast<int>(r.dims.size()));
  } else if (same && H5Sget_simple_extent_type(space) == H5S_SCALAR) {
    same = r.dims.empty();
  } else if (same) {
    std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(rank, 0)));
    H5Sget_simple_extent_dims(space, dims.data(), nullptr);
    same = dims == r.dims;
  }
  H5Tclose(type);
  H5Sclose(space);
  return same;
}

// Rewrites dataset `path` with the same type, shape and values but stored otherwise: in chunks
// (deflated), or with its raw data in the external file `external` (written here).
enum class Storage { chunked, external };
inline void restore_as(const std::filesystem::path& file, const std::string& path, Storage storage,
                       const std::filesystem::path& external) {
  quiet_hdf5();
  std::vector<char> data;
  std::vector<hsize_t> dims;
  hid_t type = -1;
  {
    Id f(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "open " + file.string());
    Id ds(H5Dopen2(f.get(), path.c_str(), H5P_DEFAULT), H5Dclose, "open " + path);
    type = H5Dget_type(ds.get());
    Id space(H5Dget_space(ds.get()), H5Sclose, "space of " + path);
    dims.resize(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space.get())));
    H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    data.resize(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space.get())) * H5Tget_size(type));
    h5_check(H5Dread(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), "read " + path);
  }
  remove_item(file, {path, ""});
  Id f(H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose, "open " + file.string());
  Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose, "dataspace");
  Id dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "dcpl");
  if (storage == Storage::chunked) {
    h5_check(H5Pset_chunk(dcpl.get(), static_cast<int>(dims.size()), dims.data()), "chunks");
    h5_check(H5Pset_deflate(dcpl.get(), 6), "deflate");
  } else {
    std::ofstream(external, std::ios::binary).write(data.data(), static_cast<std::streamsize>(data.size()));
    h5_check(H5Pset_external(dcpl.get(), external.c_str(), 0, data.size()), "external storage");
  }
  Id ds(H5Dcreate2(f.get(), path.c_str(), type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), H5Dclose,
        "create " + path);
  h5_check(H5Dwrite(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), "write " + path);
  H5Tclose(type);
}

// A fixed-length string type of `size` bytes (owned by the returned Id).
inline hid_t string_type(std::size_t size, bool variable = false) {
  const hid_t t = H5Tcopy(H5T_C_S1);
  h5_check(t, "string type");
  h5_check(H5Tset_size(t, variable ? H5T_VARIABLE : size), "string size");
  return t;
}

}  // namespace segwave::hostile
