#include "runtime/output/hdf5.hpp"

#include "grainlab/build_info.hpp"
#include "runtime/atomic_file.hpp"
#include "runtime/errors.hpp"

#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace grainlab::hdf5 {

static_assert(std::is_same_v<hid_t, std::int64_t>, "hdf5.hpp stores hid_t as std::int64_t (HDF5 >= 1.10)");

namespace {

void silence_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

/// What fail() reports of HDF5's error stack: the innermost message, and the errno its file driver recorded
/// ("..., errno = 28, error message = ...": the sec2 driver's words for a failed write), 0 if none.
struct Hdf5Detail {
  std::string message;
  int error_number = 0;
};

herr_t collect_detail(unsigned n, const H5E_error2_t* err, void* data) {
  auto* out = static_cast<Hdf5Detail*>(data);
  if (err->desc == nullptr) return 0;
  if (n == 0) out->message = err->desc;
  const char* at = std::strstr(err->desc, "errno = ");
  if (at != nullptr && out->error_number == 0) out->error_number = std::atoi(at + 8);
  return 0;
}

/// The innermost message of HDF5's error stack (then cleared), "" if the stack is empty.
Hdf5Detail hdf5_detail() {
  Hdf5Detail detail;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, collect_detail, &detail);
  H5Eclear2(H5E_DEFAULT);
  return detail;
}

std::string where(const std::string& file, const std::string& path) {
  return " (file '" + file + "', object '" + path + "')";
}

[[noreturn]] void fail(const std::string& what, const std::string& file, const std::string& path) {
  const Hdf5Detail detail = hdf5_detail();
  const std::string message =
      "HDF5: " + what + where(file, path) + (detail.message.empty() ? "" : ": " + detail.message);
  if (is_disk_full_errno(detail.error_number))
    throw DiskFullError(message + " (" + std::strerror(detail.error_number) +
                        "; free space or raise the quota or file-size limit, then rerun the same command)");
  throw std::runtime_error(message);
}

[[noreturn]] void misuse(const std::string& what, const std::string& file, const std::string& path) {
  throw std::invalid_argument("HDF5: " + what + where(file, path));
}

/// Owns `id` (checked: a negative id throws naming `what`).
Handle owned(hid_t id, const std::string& what, const std::string& file, const std::string& path) {
  if (id < 0) fail(what, file, path);
  return Handle(id);
}

void check(herr_t status, const std::string& what, const std::string& file, const std::string& path) {
  if (status < 0) fail(what, file, path);
}

std::string join(const std::string& base, const std::string& rel) {
  if (!rel.empty() && rel.front() == '/') return rel;
  if (base == "/") return "/" + rel;
  return base + "/" + rel;
}

template <class T>
hid_t memory_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_NATIVE_DOUBLE;
  if constexpr (std::is_same_v<T, std::int64_t>) return H5T_NATIVE_INT64;
  if constexpr (std::is_same_v<T, std::uint64_t>) return H5T_NATIVE_UINT64;
  if constexpr (std::is_same_v<T, std::int32_t>) return H5T_NATIVE_INT32;
  if constexpr (std::is_same_v<T, std::uint8_t>) return H5T_NATIVE_UINT8;
}

/// Portable little-endian type stored in the file for T.
template <class T>
hid_t file_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_IEEE_F64LE;
  if constexpr (std::is_same_v<T, std::int64_t>) return H5T_STD_I64LE;
  if constexpr (std::is_same_v<T, std::uint64_t>) return H5T_STD_U64LE;
  if constexpr (std::is_same_v<T, std::int32_t>) return H5T_STD_I32LE;
  if constexpr (std::is_same_v<T, std::uint8_t>) return H5T_STD_U8LE;
}

template <class T>
const char* type_name() {
  if constexpr (std::is_same_v<T, double>) return "double";
  if constexpr (std::is_same_v<T, std::int64_t>) return "int64";
  if constexpr (std::is_same_v<T, std::uint64_t>) return "uint64";
  if constexpr (std::is_same_v<T, std::int32_t>) return "int32";
  if constexpr (std::is_same_v<T, std::uint8_t>) return "uint8";
}

/// Stored type name for messages ("float64", "uint32", ...).
std::string describe(hid_t type) {
  const H5T_class_t c = H5Tget_class(type);
  const std::size_t bits = 8 * H5Tget_size(type);
  if (c == H5T_FLOAT) return "float" + std::to_string(bits);
  if (c == H5T_INTEGER) return (H5Tget_sign(type) == H5T_SGN_NONE ? "uint" : "int") + std::to_string(bits);
  if (c == H5T_STRING) return "string";
  return "non-numeric type";
}

/// Whether values stored as `stored` convert to T without any change (see the note in hdf5.hpp).
template <class T>
bool exact_conversion(hid_t stored) {
  const H5T_class_t c = H5Tget_class(stored);
  if constexpr (std::is_same_v<T, double>) {
    return c == H5T_INTEGER || (c == H5T_FLOAT && H5Tget_size(stored) <= sizeof(double));
  } else {
    if (c != H5T_INTEGER) return false;
    const bool src_signed = H5Tget_sign(stored) != H5T_SGN_NONE;
    const std::size_t src = H5Tget_size(stored);
    if (src_signed == std::is_signed_v<T>) return src <= sizeof(T);
    return !src_signed && std::is_signed_v<T> && src < sizeof(T);
  }
}

Handle simple_space(const std::vector<hsize_t>& dims, const std::vector<hsize_t>& maxdims, const std::string& file,
                    const std::string& path) {
  return owned(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxdims.empty() ? nullptr : maxdims.data()),
               "cannot create a dataspace", file, path);
}

std::vector<hsize_t> space_dims(hid_t space, const std::string& file, const std::string& path) {
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0) fail("cannot read the dataspace", file, path);
  std::vector<hsize_t> d(static_cast<std::size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(space, d.data(), nullptr) < 0) fail("cannot read the dataspace", file, path);
  return d;
}

Handle string_type(const std::string& file, const std::string& path) {
  Handle t = owned(H5Tcopy(H5T_C_S1), "cannot create a string type", file, path);
  check(H5Tset_size(t.get(), H5T_VARIABLE), "cannot create a string type", file, path);
  check(H5Tset_cset(t.get(), H5T_CSET_UTF8), "cannot create a string type", file, path);
  return t;
}

herr_t collect_name(hid_t, const char* name, const void*, void* data) {
  static_cast<std::vector<std::string>*>(data)->emplace_back(name);
  return 0;
}

herr_t collect_link(hid_t, const char* name, const H5L_info_t*, void* data) {
  static_cast<std::vector<std::string>*>(data)->emplace_back(name);
  return 0;
}

herr_t collect_attribute(hid_t, const char* name, const H5A_info_t*, void* data) {
  return collect_name(0, name, nullptr, data);
}

/// Split "a/b/c" into components (empty components, from "//" or a trailing "/", are dropped).
std::vector<std::string> components(const std::string& path) {
  std::vector<std::string> parts;
  std::size_t begin = 0;
  while (begin <= path.size()) {
    const std::size_t end = std::min(path.find('/', begin), path.size());
    if (end > begin) parts.push_back(path.substr(begin, end - begin));
    begin = end + 1;
  }
  return parts;
}

}  // namespace

// ---- Handle ----------------------------------------------------------------------------------------------

Handle& Handle::operator=(Handle&& o) noexcept {
  if (this != &o) {
    reset();
    id_ = o.id_;
    o.id_ = -1;
  }
  return *this;
}

void Handle::reset() {
  if (id_ < 0) return;
  switch (H5Iget_type(id_)) {
    case H5I_FILE: H5Fclose(id_); break;
    case H5I_GROUP: H5Gclose(id_); break;
    case H5I_DATASET: H5Dclose(id_); break;
    case H5I_ATTR: H5Aclose(id_); break;
    case H5I_DATASPACE: H5Sclose(id_); break;
    case H5I_DATATYPE: H5Tclose(id_); break;
    case H5I_GENPROP_LST: H5Pclose(id_); break;
    default: H5Idec_ref(id_); break;
  }
  id_ = -1;
}

// ---- Object: attributes ------------------------------------------------------------------------------------

namespace {

/// Create `name` on `obj` (replacing an existing attribute) and write it.
void write_attribute(hid_t obj, const std::string& name, hid_t ftype, hid_t mtype, hid_t space, const void* data,
                     const std::string& file, const std::string& path) {
  silence_hdf5();
  const std::string what = "cannot write attribute '" + name + "'";
  const htri_t exists = H5Aexists(obj, name.c_str());
  if (exists < 0) fail(what, file, path);
  if (exists > 0) check(H5Adelete(obj, name.c_str()), what, file, path);
  Handle a = owned(H5Acreate2(obj, name.c_str(), ftype, space, H5P_DEFAULT, H5P_DEFAULT), what, file, path);
  check(H5Awrite(a.get(), mtype, data), what, file, path);
}

Handle open_attribute(hid_t obj, const std::string& name, const std::string& file, const std::string& path) {
  silence_hdf5();
  const htri_t exists = H5Aexists(obj, name.c_str());
  if (exists == 0) misuse("no attribute '" + name + "'", file, path);
  if (exists < 0) fail("cannot look up attribute '" + name + "'", file, path);
  return owned(H5Aopen(obj, name.c_str(), H5P_DEFAULT), "cannot open attribute '" + name + "'", file, path);
}

hssize_t attribute_size(hid_t attr, const std::string& what, const std::string& file, const std::string& path) {
  Handle space = owned(H5Aget_space(attr), what, file, path);
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  if (n < 0) fail(what, file, path);
  return n;
}

}  // namespace

void Object::set_attribute(const std::string& name, const std::string& value) {
  Handle space = owned(H5Screate(H5S_SCALAR), "cannot create a dataspace", file_, path_);
  Handle type = string_type(file_, path_);
  const char* p = value.c_str();
  write_attribute(id(), name, type.get(), type.get(), space.get(), &p, file_, path_);
}

void Object::set_attribute(const std::string& name, double value) {
  Handle space = owned(H5Screate(H5S_SCALAR), "cannot create a dataspace", file_, path_);
  write_attribute(id(), name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, space.get(), &value, file_, path_);
}

void Object::set_attribute(const std::string& name, std::int64_t value) {
  Handle space = owned(H5Screate(H5S_SCALAR), "cannot create a dataspace", file_, path_);
  write_attribute(id(), name, H5T_STD_I64LE, H5T_NATIVE_INT64, space.get(), &value, file_, path_);
}

void Object::set_attribute(const std::string& name, const std::vector<double>& values) {
  Handle space = simple_space({values.size()}, {}, file_, path_);
  write_attribute(id(), name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, space.get(), values.data(), file_, path_);
}

void Object::set_attribute(const std::string& name, const std::vector<std::string>& values) {
  Handle space = simple_space({values.size()}, {}, file_, path_);
  Handle type = string_type(file_, path_);
  std::vector<const char*> p;
  for (const std::string& v : values) p.push_back(v.c_str());
  write_attribute(id(), name, type.get(), type.get(), space.get(), p.data(), file_, path_);
}

bool Object::has_attribute(const std::string& name) const {
  silence_hdf5();
  const htri_t e = H5Aexists(id(), name.c_str());
  if (e < 0) fail("cannot look up attribute '" + name + "'", file_, path_);
  return e > 0;
}

std::vector<std::string> Object::attribute_names() const {
  silence_hdf5();
  std::vector<std::string> names;
  hsize_t idx = 0;
  check(H5Aiterate2(id(), H5_INDEX_NAME, H5_ITER_INC, &idx, collect_attribute, &names), "cannot list attributes",
        file_, path_);
  return names;
}

std::vector<std::string> Object::string_array_attribute(const std::string& name) const {
  const std::string what = "cannot read string attribute '" + name + "'";
  Handle a = open_attribute(id(), name, file_, path_);
  Handle stored = owned(H5Aget_type(a.get()), what, file_, path_);
  if (H5Tget_class(stored.get()) != H5T_STRING)
    misuse("attribute '" + name + "' is " + describe(stored.get()) + ", not a string", file_, path_);
  const std::size_t n = static_cast<std::size_t>(attribute_size(a.get(), what, file_, path_));
  std::vector<std::string> out;
  if (H5Tis_variable_str(stored.get()) > 0) {
    Handle mem = string_type(file_, path_);
    std::vector<char*> p(n, nullptr);
    if (n > 0) check(H5Aread(a.get(), mem.get(), p.data()), what, file_, path_);
    for (char* c : p) {
      out.emplace_back(c != nullptr ? c : "");
      H5free_memory(c);
    }
    return out;
  }
  const std::size_t len = H5Tget_size(stored.get());
  Handle mem = owned(H5Tcopy(H5T_C_S1), what, file_, path_);
  check(H5Tset_size(mem.get(), len), what, file_, path_);
  std::string buf(n * len, '\0');
  if (n > 0) check(H5Aread(a.get(), mem.get(), buf.data()), what, file_, path_);
  for (std::size_t i = 0; i < n; ++i) {
    std::string s = buf.substr(i * len, len);
    out.push_back(s.substr(0, s.find('\0')));
  }
  return out;
}

std::string Object::string_attribute(const std::string& name) const {
  std::vector<std::string> v = string_array_attribute(name);
  if (v.size() != 1) misuse("attribute '" + name + "' is not a scalar", file_, path_);
  return v[0];
}

std::vector<double> Object::double_array_attribute(const std::string& name) const {
  const std::string what = "cannot read attribute '" + name + "'";
  Handle a = open_attribute(id(), name, file_, path_);
  Handle stored = owned(H5Aget_type(a.get()), what, file_, path_);
  if (!exact_conversion<double>(stored.get()))
    misuse("attribute '" + name + "' is " + describe(stored.get()) + ", not readable as double", file_, path_);
  std::vector<double> v(static_cast<std::size_t>(attribute_size(a.get(), what, file_, path_)));
  if (!v.empty()) check(H5Aread(a.get(), H5T_NATIVE_DOUBLE, v.data()), what, file_, path_);
  return v;
}

double Object::double_attribute(const std::string& name) const {
  const std::vector<double> v = double_array_attribute(name);
  if (v.size() != 1) misuse("attribute '" + name + "' is not a scalar", file_, path_);
  return v[0];
}

std::int64_t Object::int_attribute(const std::string& name) const {
  const std::string what = "cannot read attribute '" + name + "'";
  Handle a = open_attribute(id(), name, file_, path_);
  Handle stored = owned(H5Aget_type(a.get()), what, file_, path_);
  if (!exact_conversion<std::int64_t>(stored.get()))
    misuse("attribute '" + name + "' is " + describe(stored.get()) + ", not readable as int64", file_, path_);
  if (attribute_size(a.get(), what, file_, path_) != 1) misuse("attribute '" + name + "' is not a scalar", file_, path_);
  std::int64_t v = 0;
  check(H5Aread(a.get(), H5T_NATIVE_INT64, &v), what, file_, path_);
  return v;
}

// ---- Dataset -------------------------------------------------------------------------------------------------

std::vector<std::size_t> Dataset::dims() const {
  Handle space = owned(H5Dget_space(id()), "cannot read the dataspace", file_, path_);
  const std::vector<hsize_t> d = space_dims(space.get(), file_, path_);
  return std::vector<std::size_t>(d.begin(), d.end());
}

template <class T>
Array<T> Dataset::read() const {
  silence_hdf5();
  const std::string what = std::string("cannot read dataset as ") + type_name<T>();
  Handle stored = owned(H5Dget_type(id()), what, file_, path_);
  if (!exact_conversion<T>(stored.get()))
    misuse(std::string("dataset holds ") + describe(stored.get()) + ", which does not convert exactly to " +
               type_name<T>(),
           file_, path_);
  Array<T> out;
  out.dims = dims();
  std::size_t n = 1;
  for (std::size_t d : out.dims) n *= d;
  out.values.resize(n);
  if (n > 0) check(H5Dread(id(), memory_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.values.data()), what, file_, path_);
  return out;
}

// ---- Table ---------------------------------------------------------------------------------------------------

std::size_t Table::rows() const { return dims().at(0); }
std::size_t Table::cols() const { return dims().at(1); }

template <class T>
void Table::append_row(const std::vector<T>& row) {
  if (row.size() != cols())
    misuse("row of " + std::to_string(row.size()) + " values for a table of " + std::to_string(cols()) + " columns",
           file_, path_);
  append(row.data(), 1);
}

template <class T>
void Table::append_rows(const std::vector<T>& block) {
  const std::size_t c = cols();
  if (block.size() % c != 0)
    misuse("block of " + std::to_string(block.size()) + " values is not whole rows of " + std::to_string(c) + " columns",
           file_, path_);
  if (!block.empty()) append(block.data(), block.size() / c);
}

template <class T>
void Table::append(const T* data, std::size_t nrows) {
  silence_hdf5();
  const std::string what = "cannot append to table";
  {
    Handle stored = owned(H5Dget_type(id()), what, file_, path_);
    Handle want = owned(H5Tcopy(file_type<T>()), what, file_, path_);
    if (H5Tequal(stored.get(), want.get()) <= 0)
      misuse(std::string("appending ") + type_name<T>() + " rows to a table of " + describe(stored.get()), file_, path_);
  }
  const hsize_t old_rows = rows(), c = cols();
  const hsize_t new_dims[2] = {old_rows + nrows, c};
  check(H5Dset_extent(id(), new_dims), what, file_, path_);
  Handle fspace = owned(H5Dget_space(id()), what, file_, path_);
  const hsize_t start[2] = {old_rows, 0}, count[2] = {nrows, c};
  check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start, nullptr, count, nullptr), what, file_, path_);
  Handle mspace = simple_space({nrows, c}, {}, file_, path_);
  check(H5Dwrite(id(), memory_type<T>(), mspace.get(), fspace.get(), H5P_DEFAULT, data), what, file_, path_);
  check(H5Fflush(id(), H5F_SCOPE_GLOBAL), "cannot flush after append", file_, path_);
}

// ---- Group ---------------------------------------------------------------------------------------------------

std::string Group::child_path(const std::string& path) const { return join(path_, path); }

bool Group::contains(const std::string& path) const {
  silence_hdf5();
  // H5Lexists needs every parent to exist, so walk the components.
  std::string rel = path.empty() || path.front() != '/' ? "" : "/";
  for (const std::string& part : components(path)) {
    rel += (rel.empty() || rel == "/" ? "" : "/") + part;
    const htri_t e = H5Lexists(id(), rel.c_str(), H5P_DEFAULT);
    if (e < 0) fail("cannot look up '" + rel + "'", file_, path_);
    if (e == 0) return false;
  }
  return true;
}

namespace {
H5I_type_t kind_of(hid_t loc, const std::string& path) {
  const hid_t o = H5Oopen(loc, path.c_str(), H5P_DEFAULT);
  if (o < 0) {
    H5Eclear2(H5E_DEFAULT);
    return H5I_BADID;
  }
  const H5I_type_t t = H5Iget_type(o);
  H5Oclose(o);
  return t;
}
}  // namespace

bool Group::is_group(const std::string& path) const { return contains(path) && kind_of(id(), path) == H5I_GROUP; }
bool Group::is_dataset(const std::string& path) const { return contains(path) && kind_of(id(), path) == H5I_DATASET; }

std::vector<std::string> Group::members() const {
  silence_hdf5();
  std::vector<std::string> names;
  hsize_t idx = 0;
  check(H5Literate(id(), H5_INDEX_NAME, H5_ITER_INC, &idx, collect_link, &names), "cannot list members", file_, path_);
  return names;
}

Group Group::group(const std::string& path) {
  silence_hdf5();
  std::string rel = path.empty() || path.front() != '/' ? "" : "/";
  for (const std::string& part : components(path)) {
    rel += (rel.empty() || rel == "/" ? "" : "/") + part;
    const htri_t e = H5Lexists(id(), rel.c_str(), H5P_DEFAULT);
    if (e < 0) fail("cannot look up group", file_, child_path(rel));
    if (e == 0) {
      Handle g = owned(H5Gcreate2(id(), rel.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "cannot create group",
                       file_, child_path(rel));
    } else if (kind_of(id(), rel) != H5I_GROUP) {
      misuse("exists and is not a group", file_, child_path(rel));
    }
  }
  return open_group(path);
}

Group Group::open_group(const std::string& path) const {
  silence_hdf5();
  const std::string full = child_path(path);
  if (!contains(path)) misuse("no such group", file_, full);
  if (kind_of(id(), path) != H5I_GROUP) misuse("not a group", file_, full);
  return Group(owned(H5Gopen2(id(), path.c_str(), H5P_DEFAULT), "cannot open group", file_, full), file_, full);
}

Dataset Group::open_dataset(const std::string& path) const {
  silence_hdf5();
  const std::string full = child_path(path);
  if (!contains(path)) misuse("no such dataset", file_, full);
  if (kind_of(id(), path) != H5I_DATASET) misuse("not a dataset", file_, full);
  return Dataset(owned(H5Dopen2(id(), path.c_str(), H5P_DEFAULT), "cannot open dataset", file_, full), file_, full);
}

void Group::prepare_new(const std::string& name, const std::string& full) {
  const std::size_t slash = name.find_last_of('/');
  if (name.empty() || slash + 1 == name.size()) misuse("empty name", file_, full);
  if (slash != std::string::npos && slash > 0) group(name.substr(0, slash));
  if (contains(name)) misuse("already exists", file_, full);
}

template <class T>
Dataset Group::write(const std::string& name, const std::vector<T>& values) {
  return write_dims(name, values, {values.size()});
}

template <class T>
Dataset Group::write(const std::string& name, const std::vector<T>& values, std::size_t rows, std::size_t cols) {
  if (values.size() != rows * cols)
    misuse(std::to_string(values.size()) + " values for a " + std::to_string(rows) + " x " + std::to_string(cols) +
               " dataset",
           file_, child_path(name));
  return write_dims(name, values, {rows, cols});
}

template <class T>
Dataset Group::write_dims(const std::string& name, const std::vector<T>& values, const std::vector<std::size_t>& dims) {
  silence_hdf5();
  const std::string full = child_path(name);
  prepare_new(name, full);
  Handle space = simple_space(std::vector<hsize_t>(dims.begin(), dims.end()), {}, file_, full);
  Handle d = owned(H5Dcreate2(id(), name.c_str(), file_type<T>(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   "cannot create dataset", file_, full);
  if (!values.empty())
    check(H5Dwrite(d.get(), memory_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "cannot write dataset",
          file_, full);
  return Dataset(std::move(d), file_, full);
}

template <class T>
Table Group::create_table(const std::string& name, std::size_t cols, std::size_t chunk_rows) {
  silence_hdf5();
  const std::string full = child_path(name);
  if (cols == 0 || chunk_rows == 0) misuse("a table needs at least one column and one row per chunk", file_, full);
  prepare_new(name, full);
  Handle space = simple_space({0, cols}, {H5S_UNLIMITED, cols}, file_, full);
  Handle dcpl = owned(H5Pcreate(H5P_DATASET_CREATE), "cannot create table properties", file_, full);
  const hsize_t chunk[2] = {chunk_rows, cols};
  check(H5Pset_chunk(dcpl.get(), 2, chunk), "cannot set the table chunk", file_, full);
  if constexpr (std::is_same_v<T, double>) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    check(H5Pset_fill_value(dcpl.get(), H5T_NATIVE_DOUBLE, &nan), "cannot set the table fill value", file_, full);
  }
  Handle d = owned(H5Dcreate2(id(), name.c_str(), file_type<T>(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                   "cannot create table", file_, full);
  check(H5Fflush(d.get(), H5F_SCOPE_GLOBAL), "cannot flush", file_, full);
  return Table(std::move(d), file_, full);
}

Table Group::open_table(const std::string& path) const {
  Dataset d = open_dataset(path);
  Handle space = owned(H5Dget_space(d.id()), "cannot read the dataspace", file_, d.path());
  std::vector<hsize_t> maxdims(2);
  if (H5Sget_simple_extent_ndims(space.get()) != 2) misuse("not a 2-D table", file_, d.path());
  check(H5Sget_simple_extent_dims(space.get(), nullptr, maxdims.data()), "cannot read the dataspace", file_, d.path());
  if (maxdims[0] != H5S_UNLIMITED) misuse("not an extendible table (fixed row count)", file_, d.path());
  return Table(std::move(d.handle_), file_, d.path());
}

// ---- File ----------------------------------------------------------------------------------------------------

File File::create(const std::string& path) {
  silence_hdf5();
  return File(owned(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "cannot create file", path, "/"),
              path, true);
}

File File::create_pending(const std::string& path) {
  File f = create(path + "." + std::to_string(::getpid()) + ".tmp");
  f.commit_path_ = path;
  return f;
}

File::File(File&& o) noexcept
    : Group(std::move(o)), writable_(o.writable_), commit_path_(std::exchange(o.commit_path_, std::string())) {}

File::~File() {
  if (commit_path_.empty()) return;
  handle_.reset();  // an uncommitted pending file: close and drop the temporary
  std::error_code ec;
  std::filesystem::remove(file_, ec);
}

void File::commit() {
  if (commit_path_.empty()) misuse("commit() of a file not made by create_pending()", file_, "/");
  const ssize_t open_objects =
      H5Fget_obj_count(id(), H5F_OBJ_DATASET | H5F_OBJ_GROUP | H5F_OBJ_DATATYPE | H5F_OBJ_ATTR | H5F_OBJ_LOCAL);
  if (open_objects != 0)
    throw std::logic_error("HDF5: commit() with " + std::to_string(open_objects) + " objects still open (file '" +
                           file_ + "')");
  flush();
  check(H5Fclose(handle_.release()), "cannot close", file_, "/");  // the last metadata is written here
  commit_file_durably(file_, commit_path_);
  file_ = std::exchange(commit_path_, std::string());
  writable_ = false;
}

namespace {
Handle open_file(const std::string& path, unsigned flags) {
  silence_hdf5();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) misuse("no such file", path, "/");
  return owned(H5Fopen(path.c_str(), flags, H5P_DEFAULT), "cannot open file", path, "/");
}
}  // namespace

File File::open_read_only(const std::string& path) { return File(open_file(path, H5F_ACC_RDONLY), path, false); }
File File::open_read_write(const std::string& path) { return File(open_file(path, H5F_ACC_RDWR), path, true); }

void File::flush() { check(H5Fflush(id(), H5F_SCOPE_GLOBAL), "cannot flush", file_, path_); }

Table create_series_table(Group& parent, const std::string& name, const std::vector<SeriesColumn>& columns,
                          std::size_t chunk_rows) {
  Table t = parent.create_table<double>(name, columns.size(), chunk_rows);
  std::vector<std::string> names, units;
  for (const SeriesColumn& c : columns) {
    names.push_back(c.name);
    units.push_back(c.unit);
  }
  t.set_attribute("columns", names);
  t.set_attribute("units", units);
  return t;
}

void set_provenance(Group& root, const std::string& protocol, const std::string& units,
                    const std::string& sign_convention) {
  root.set_attribute("program", "grainlab");
  root.set_attribute("version", build_info::version);
  root.set_attribute("git_revision", build_info::git_revision);
  root.set_attribute("protocol", protocol);
  root.set_attribute("units", units);
  root.set_attribute("sign_convention", sign_convention);
}

// ---- explicit instantiations ---------------------------------------------------------------------------------

#define GRAINLAB_HDF5_INSTANTIATE(T)                                                                              \
  template Array<T> Dataset::read<T>() const;                                                                     \
  template void Table::append_row<T>(const std::vector<T>&);                                                      \
  template void Table::append_rows<T>(const std::vector<T>&);                                                     \
  template Dataset Group::write<T>(const std::string&, const std::vector<T>&);                                    \
  template Dataset Group::write<T>(const std::string&, const std::vector<T>&, std::size_t, std::size_t);          \
  template Table Group::create_table<T>(const std::string&, std::size_t, std::size_t);
GRAINLAB_HDF5_INSTANTIATE(double)
GRAINLAB_HDF5_INSTANTIATE(std::int64_t)
GRAINLAB_HDF5_INSTANTIATE(std::uint64_t)
GRAINLAB_HDF5_INSTANTIATE(std::int32_t)
GRAINLAB_HDF5_INSTANTIATE(std::uint8_t)  // opaque byte blobs (e.g. an exact checkpoint image inside a specimen file)
#undef GRAINLAB_HDF5_INSTANTIATE

}  // namespace grainlab::hdf5
