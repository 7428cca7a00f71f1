#pragma once
/// @file errors.hpp
/// @brief Project exception types; the CLI maps them to documented exit codes.
#include <stdexcept>
#include <string>

namespace grainlab {

/// Bad input (config file, --set override, packing file): raised before any work starts. Exit code 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A run that cannot go on (numerical fault, unreachable criterion). Exit code 3.
struct SimulationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A write refused for lack of space: a full disk, quota or file-size limit (ENOSPC, EDQUOT, EFBIG). The message
/// names the file and the bytes needed; what was written before stays readable (atomic replacement, the last good
/// checkpoint, complete series rows), so a rerun after space is freed resumes. Exit code kExitDiskFull.
struct DiskFullError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Exit code of a run stopped by a full disk (EX_IOERR of sysexits.h).
constexpr int kExitDiskFull = 74;

}  // namespace grainlab
