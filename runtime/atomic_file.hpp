#pragma once
/// @file atomic_file.hpp
/// @brief The one way a file is replaced (manifest, status, config, TSV and CSV tables, PNG, VTK, checkpoint,
/// committed HDF5 files): written under a unique temporary name in the same folder, every write and the close
/// checked, the file fsynced, renamed over the target, the folder fsynced. Readers see the old or the new
/// content, never part of one, whatever kills the process or the power, and two writers at once each publish a
/// whole file. A write refused for lack of space becomes a DiskFullError naming the file and the bytes needed.
/// Also the one way a whole file is read back (read_whole_file).
#include <cstdint>
#include <string>

namespace grainlab {

/// True for the errno values of a full disk, a full quota or a file-size limit (ENOSPC, EDQUOT, EFBIG).
bool is_disk_full_errno(int error_number);

/// Throw the error of a failed write, close or fsync of `file` (`what`: e.g. "write failed"): a DiskFullError
/// ("<file>: <what>: No space left on device (N bytes needed)") for is_disk_full_errno, else std::runtime_error.
[[noreturn]] void throw_write_error(const std::string& file, const std::string& what, int error_number,
                                    std::uint64_t bytes_needed);

/// Write all of `size` bytes to the open descriptor `fd` of `file` (EINTR and short writes retried); throws as
/// throw_write_error. `bytes_needed`: what the whole operation needs, for the message.
void write_all(int fd, const char* data, std::size_t size, const std::string& file, std::uint64_t bytes_needed);

/// Replace `path` by `content` atomically and durably (see the file comment). No temporary is left behind,
/// on success or failure.
void write_file_atomically(const std::string& path, const std::string& content);

/// Publish a completely written and closed file `written` (in the folder of `path`) under `path` durably: fsync
/// it, rename it over `path`, fsync the folder. Throws as throw_write_error.
void commit_file_durably(const std::string& written, const std::string& path);

/// Copy `from` to `to` atomically and durably (a specimen published to a shared cache).
void copy_file_atomically(const std::string& from, const std::string& to);

/// Who answers for a file that cannot be read: the user who named it (InputError, exit 2), or the program that
/// wrote it itself (std::runtime_error).
enum class FileOrigin { input, own };

/// The whole content of `path`, byte for byte. A file that cannot be opened or read throws
/// "<path>: cannot read <what> (<system reason>)", an InputError or (FileOrigin::own) a std::runtime_error.
std::string read_whole_file(const std::string& path, const std::string& what = "the file",
                            FileOrigin origin = FileOrigin::input);

}  // namespace grainlab
