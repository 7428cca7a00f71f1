#pragma once
/// @file hdf5.hpp
/// @brief A thin RAII layer over the HDF5 C API: files, nested groups, attributes, 1-D/2-D datasets of
/// double / int64 / uint64 / int32, and an extendible (unlimited-rows) table for time series that is flushed
/// after every append. HDF5 itself stays out of this header.
///
/// Errors: anything HDF5 refuses becomes a std::runtime_error "HDF5: <what> (file '<f>', object '<path>'):
/// <innermost HDF5 message>"; a caller mistake (wrong sizes, wrong element type) is std::invalid_argument with
/// the same naming. HDF5's automatic error-stack printing is switched off. The serial HDF5 of Debian is not
/// thread-safe: use these objects from one thread.
///
/// Crash safety (HDF5 1.10, default file format, no SWMR): Table::append_* ends with H5Fflush, which writes
/// the data and all metadata the library holds to the OS. If the process dies after an append returned
/// (crash, kill -9, _exit without closing), the file opens with every row appended so far. Not covered: a
/// death *during* an append or flush (HDF5 has no journal; the file may then need `h5clear`/be lost), and a
/// power or OS failure (H5Fflush does not fsync). The file is created with the earliest-format bounds on
/// purpose: the "latest" format marks the superblock as open-for-write, and a crashed file would then refuse
/// to open until `h5clear -s` is run on it.
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "runtime/run_directory.hpp"

namespace grainlab::hdf5 {

/// Values read back from a dataset, row-major, with its dimensions (1 entry for 1-D, 2 for rows × cols).
template <class T>
struct Array {
  std::vector<T> values;
  std::vector<std::size_t> dims;
  std::size_t rows() const { return dims.empty() ? 0 : dims[0]; }
  std::size_t cols() const { return dims.size() < 2 ? 1 : dims[1]; }
};

/// Element types datasets and tables may hold: double, std::int64_t, std::uint64_t, std::int32_t, std::uint8_t (bytes).
/// Reading converts only where no value can change: any integer type to double, narrower to wider integers
/// of the same signedness, unsigned to a wider signed type. Anything else (double to integer, uint64 to
/// int64, int64 to int32) throws std::invalid_argument instead of truncating or clamping.

/// An owned HDF5 identifier (move-only); closes it with the close function of its kind.
class Handle {
 public:
  Handle() = default;
  explicit Handle(std::int64_t id) : id_(id) {}
  Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }
  std::int64_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  void reset();
  /// Give up ownership (the caller closes it, checking the result).
  std::int64_t release() {
    const std::int64_t id = id_;
    id_ = -1;
    return id;
  }

 private:
  std::int64_t id_ = -1;
};

/// Anything that carries attributes: a file (its root group), a group, a dataset.
class Object {
 public:
  Object(Object&&) noexcept = default;
  Object& operator=(Object&&) noexcept = default;
  virtual ~Object() = default;

  const std::string& file_name() const { return file_; }
  const std::string& path() const { return path_; }  ///< absolute path inside the file, "/" for the root

  /// Set (create or replace) an attribute. Strings are stored as variable-length UTF-8 (h5py reads them as str).
  void set_attribute(const std::string& name, const std::string& value);
  void set_attribute(const std::string& name, const char* value) { set_attribute(name, std::string(value)); }
  void set_attribute(const std::string& name, double value);
  void set_attribute(const std::string& name, std::int64_t value);
  void set_attribute(const std::string& name, int value) { set_attribute(name, static_cast<std::int64_t>(value)); }
  /// A small 1-D double array (e.g. a box size, 3 components).
  void set_attribute(const std::string& name, const std::vector<double>& values);
  /// A 1-D array of strings (e.g. the column names of a table); pass a std::vector<std::string> explicitly.
  void set_attribute(const std::string& name, const std::vector<std::string>& values);

  bool has_attribute(const std::string& name) const;
  std::vector<std::string> attribute_names() const;  ///< in name order
  std::string string_attribute(const std::string& name) const;
  double double_attribute(const std::string& name) const;         ///< scalar; integer attributes convert
  std::int64_t int_attribute(const std::string& name) const;      ///< scalar integer attribute
  std::vector<double> double_array_attribute(const std::string& name) const;  ///< any size
  std::vector<std::string> string_array_attribute(const std::string& name) const;  ///< any size

 protected:
  friend class Group;
  Object(Handle h, std::string file, std::string path) : handle_(std::move(h)), file_(std::move(file)), path_(std::move(path)) {}
  std::int64_t id() const { return handle_.get(); }
  Handle handle_;
  std::string file_;
  std::string path_;
};

/// A dataset of any rank opened for reading (and, for a Table, appending).
class Dataset : public Object {
 public:
  std::vector<std::size_t> dims() const;
  /// All values, row-major, converted to T where that is exact (see Array).
  template <class T>
  Array<T> read() const;

 protected:
  friend class Group;
  Dataset(Handle h, std::string file, std::string path) : Object(std::move(h), std::move(file), std::move(path)) {}
};

/// An extendible 2-D dataset: fixed number of columns, unlimited rows, chunked. Every append extends the
/// dataset, writes the rows and flushes the file (see the crash-safety note at the top of this file).
class Table : public Dataset {
 public:
  std::size_t rows() const;
  std::size_t cols() const;
  /// One row of exactly cols() values; T must be the element type the table was created with.
  template <class T>
  void append_row(const std::vector<T>& row);
  /// A block of whole rows, row-major (size a multiple of cols(); an empty block is a no-op).
  template <class T>
  void append_rows(const std::vector<T>& block);

 private:
  friend class Group;
  Table(Handle h, std::string file, std::string path) : Dataset(std::move(h), std::move(file), std::move(path)) {}
  template <class T>
  void append(const T* data, std::size_t nrows);
};

/// A group: holds groups and datasets. Paths are relative ("a/b/c") or absolute ("/a/b").
class Group : public Object {
 public:
  /// Open the group at `path`, creating it and any missing parents (file must be writable).
  Group group(const std::string& path);
  /// Open an existing group; throws if it is missing.
  Group open_group(const std::string& path) const;

  bool contains(const std::string& path) const;  ///< a link of that name exists (every parent too)
  bool is_group(const std::string& path) const;
  bool is_dataset(const std::string& path) const;
  /// Names of the direct members, in name order.
  std::vector<std::string> members() const;

  /// Write a new 1-D dataset (parents created on demand); throws if `name` exists.
  template <class T>
  Dataset write(const std::string& name, const std::vector<T>& values);
  /// Write a new 2-D dataset rows × cols, row-major; values.size() must be rows * cols.
  template <class T>
  Dataset write(const std::string& name, const std::vector<T>& values, std::size_t rows, std::size_t cols);

  Dataset open_dataset(const std::string& path) const;
  template <class T>
  Array<T> read(const std::string& path) const {
    return open_dataset(path).read<T>();
  }

  /// New extendible table of element type T with `cols` columns and 0 rows; chunks of `chunk_rows` rows.
  /// Double tables use NaN as fill value, so rows that were extended but never written read as NaN.
  template <class T>
  Table create_table(const std::string& name, std::size_t cols, std::size_t chunk_rows = 256);
  /// Open an existing extendible 2-D table (to append after a restart, or to read it).
  Table open_table(const std::string& path) const;

 protected:
  Group(Handle h, std::string file, std::string path) : Object(std::move(h), std::move(file), std::move(path)) {}

 private:
  std::string child_path(const std::string& path) const;
  /// Create the parents of a new object `name` and refuse an existing one.
  void prepare_new(const std::string& name, const std::string& full);
  template <class T>
  Dataset write_dims(const std::string& name, const std::vector<T>& values, const std::vector<std::size_t>& dims);
};

/// An HDF5 file; as a Group it is the root group "/".
class File : public Group {
 public:
  /// Create a new file, truncating any existing one.
  static File create(const std::string& path);
  /// A new file that appears at `path` only when commit() returns: it is written as `path.<pid>.tmp`; commit()
  /// closes it, fsyncs it and renames it over `path`, so a run killed at any moment (kill -9 included) leaves
  /// the previous complete `path` or the new one, never part of one. Destroyed without commit() (an exception
  /// while writing), the temporary file is removed and `path` is untouched.
  static File create_pending(const std::string& path);
  /// Publish a create_pending() file (see there). Every group, dataset and table opened from it must be closed
  /// (out of scope) first: HDF5 would otherwise keep writing after the rename (std::logic_error).
  void commit();
  static File open_read_only(const std::string& path);
  /// Open an existing file for appending (e.g. a resumed run).
  static File open_read_write(const std::string& path);
  /// Write everything HDF5 buffers for this file to the OS.
  void flush();
  bool writable() const { return writable_; }

 File(File&& o) noexcept;
  File& operator=(File&&) = delete;
  ~File() override;

 private:
  File(Handle h, std::string file, bool writable) : Group(std::move(h), std::move(file), "/"), writable_(writable) {}
  bool writable_ = false;
  std::string commit_path_;  ///< final name of a create_pending() file not yet committed ("" otherwise)
};

/// The root attributes every grainlab file carries (ARCHITECTURE.md, "Output files"): `program`, `version`,
/// `protocol` (what wrote it), `units` and `sign_convention`.
inline constexpr const char* kCompressionPositive = "compression positive for stresses and strains";
void set_provenance(Group& root, const std::string& protocol, const std::string& units = "SI",
                    const std::string& sign_convention = kCompressionPositive);

/// The run's time series as an HDF5 table (layout in ARCHITECTURE.md): an extendible float64 table `name`
/// with one column per SeriesColumn and the string-array attributes `columns` and `units` (the names and
/// SI units series.tsv carries in its header).
Table create_series_table(Group& parent, const std::string& name, const std::vector<SeriesColumn>& columns,
                          std::size_t chunk_rows = 256);

}  // namespace grainlab::hdf5
