#pragma once
/// @file memory_budget.hpp
/// @brief Refuse a job that cannot fit in memory before it allocates (instead of the OOM killer an hour in):
/// its peak resident memory estimated from the grain count, against what this process may still use.
#include <cstddef>
#include <cstdint>
#include <string>

namespace grainlab {

/// Memory this process may still allocate, bytes, and where the figure comes from.
struct AvailableMemory {
  std::uint64_t bytes = 0;
  std::string source;  ///< e.g. "MemAvailable in /proc/meminfo", "cgroup v2 memory.max of /sys/fs/cgroup/x"
};

/// The least of MemAvailable (/proc/meminfo) and, for every cgroup (v2 memory.max − memory.current up the
/// hierarchy, or v1 memory.limit_in_bytes − memory.usage_in_bytes) that limits this process, its headroom.
AvailableMemory available_memory();

/// Peak resident memory of a job of `grains` particles, bytes: a fixed part (program, libraries, thread
/// stacks) plus the bytes per particle measured as the largest over the jobs (docs/validation.md, Reliability).
std::uint64_t estimated_peak_bytes(std::size_t grains);

/// "2G", "512M", "64k", "1.5GiB", "1000000" (bytes; k/M/G/T powers of 1024, optional "B"/"iB") in bytes.
/// InputError naming `what` and the accepted forms otherwise (zero and negative sizes included).
std::uint64_t parse_memory_size(const std::string& text, const std::string& what);

/// InputError (exit 2) when a job of `grains` particles is estimated to need more than `limit_bytes`
/// (`limit_source` says where the limit comes from) or, with limit_bytes = 0, than available_memory().
void require_memory(const std::string& job, std::size_t grains, std::uint64_t limit_bytes,
                    const std::string& limit_source);

/// "1.23 GiB"-style text of a byte count.
std::string format_bytes(std::uint64_t bytes);

}  // namespace grainlab
