#include "runtime/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "runtime/errors.hpp"

namespace grainlab {

namespace fs = std::filesystem;

bool is_disk_full_errno(int e) { return e == ENOSPC || e == EDQUOT || e == EFBIG; }

void throw_write_error(const std::string& file, const std::string& what, int e, std::uint64_t bytes_needed) {
  const std::string message = file + ": " + what + ": " + std::strerror(e);
  if (is_disk_full_errno(e))
    throw DiskFullError(message + " (" + std::to_string(bytes_needed) +
                        " bytes needed; free space or raise the quota or file-size limit, then rerun the same command)");
  throw std::runtime_error(message);
}

void write_all(int fd, const char* data, std::size_t size, const std::string& file, std::uint64_t bytes_needed) {
  while (size > 0) {
    const ssize_t w = ::write(fd, data, size);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw_write_error(file, "write failed", errno, bytes_needed);
    }
    data += w;
    size -= static_cast<std::size_t>(w);
  }
}

namespace {

std::string folder_of(const std::string& path) {
  const std::string dir = fs::path(path).parent_path().string();
  return dir.empty() ? "." : dir;
}

/// fsync a folder so that a rename in it survives a power cut (filesystems that cannot sync a folder say EINVAL).
void sync_folder(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  if (::fsync(fd) != 0 && errno != EINVAL) {
    const int e = errno;
    ::close(fd);
    throw_write_error(dir, "fsync of the folder failed", e, 0);
  }
  ::close(fd);
}

/// Removes the temporary unless released (a failed write leaves nothing behind).
struct TemporaryFile {
  std::string path;
  int fd = -1;
  ~TemporaryFile() {
    if (fd >= 0) ::close(fd);
    if (!path.empty()) ::unlink(path.c_str());
  }
  /// Close, checking the result: NFS and quotas report write errors at close.
  void close(const std::string& target, std::uint64_t bytes_needed) {
    const int f = fd;
    fd = -1;
    if (::close(f) != 0) throw_write_error(target, "close failed", errno, bytes_needed);
  }
};

/// A new, empty, uniquely named file next to `path` (mkstemp: two writers never share one).
TemporaryFile make_temporary(const std::string& path) {
  std::string name = path + ".XXXXXX";
  std::vector<char> buf(name.begin(), name.end());
  buf.push_back('\0');
  TemporaryFile t;
  t.fd = ::mkostemp(buf.data(), O_CLOEXEC);
  if (t.fd < 0) throw_write_error(path, "cannot create a temporary file next to it", errno, 0);
  t.path = buf.data();
  ::fchmod(t.fd, 0644);  // mkstemp makes 0600; outputs are shared like any other file
  return t;
}

}  // namespace

void commit_file_durably(const std::string& written, const std::string& path) {
  const int fd = ::open(written.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw_write_error(written, "cannot open to sync", errno, 0);
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    throw_write_error(written, "fsync failed", e, 0);
  }
  ::close(fd);
  if (std::rename(written.c_str(), path.c_str()) != 0) throw_write_error(path, "rename from " + written + " failed", errno, 0);
  sync_folder(folder_of(path));
}

void write_file_atomically(const std::string& path, const std::string& content) {
  TemporaryFile t = make_temporary(path);
  // Errors name the file being replaced (its temporary goes with the error).
  write_all(t.fd, content.data(), content.size(), path, content.size());
  if (::fsync(t.fd) != 0) throw_write_error(path, "fsync failed", errno, content.size());
  t.close(path, content.size());
  if (std::rename(t.path.c_str(), path.c_str()) != 0) throw_write_error(path, "rename from " + t.path + " failed", errno, 0);
  t.path.clear();  // published
  sync_folder(folder_of(path));
}

void copy_file_atomically(const std::string& from, const std::string& to) {
  write_file_atomically(to, read_whole_file(from, "the file to copy to " + to, FileOrigin::own));
}

std::string read_whole_file(const std::string& path, const std::string& what, FileOrigin origin) {
  const auto fail = [&](int e) {
    const std::string message = path + ": cannot read " + what + (e != 0 ? " (" + std::string(std::strerror(e)) + ")" : "");
    if (origin == FileOrigin::input) throw InputError(message);
    throw std::runtime_error(message);
  };
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(errno);
  std::ostringstream s;
  s << in.rdbuf();
  // rdbuf() of an empty file sets failbit on the stream written to; only a failed read of `in` is an error.
  if (in.bad()) fail(errno);
  return s.str();
}

}  // namespace grainlab
