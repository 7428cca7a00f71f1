#include "runtime/memory_budget.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "runtime/errors.hpp"

namespace grainlab {

namespace {

namespace fs = std::filesystem;

// Measured peak resident sets (docs/validation.md, Reliability): small jobs of every kind 13-23 MB (the fixed
// part: program, libraries, HDF5, thread stacks); per grain from 0.9 kB (box, triaxial shear) and 1.4 kB (genesis)
// to 7.96 kB all included for the largest job measured, a 33,291-grain simple shear run (265 MB, its records and
// figures). One bound for every job, above all of them: 64 MiB + 8 KiB per grain.
constexpr std::uint64_t kBaseBytes = 64ull << 20;
constexpr std::uint64_t kBytesPerGrain = 8192;

constexpr std::uint64_t kNoLimit = std::numeric_limits<std::uint64_t>::max();

/// The first number in a file (a cgroup or /proc entry); kNoLimit when absent, unreadable or "max".
std::uint64_t read_number(const fs::path& p) {
  std::ifstream in(p);
  std::string word;
  if (!(in >> word) || word == "max") return kNoLimit;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(word.c_str(), &end, 10);
  return *end == '\0' ? v : kNoLimit;
}

void consider(AvailableMemory& best, std::uint64_t limit, std::uint64_t used, const std::string& source) {
  if (limit == kNoLimit || limit >= (1ull << 62)) return;  // v1 reports "no limit" as a huge page-rounded number
  const std::uint64_t left = used == kNoLimit || used >= limit ? 0 : limit - used;
  if (left < best.bytes) best = {left, source};
}

}  // namespace

AvailableMemory available_memory() {
  AvailableMemory best{kNoLimit, "no limit found"};
  {
    std::ifstream meminfo("/proc/meminfo");
    for (std::string key; meminfo >> key;) {
      std::uint64_t kib = 0;
      meminfo >> kib;
      if (key == "MemAvailable:") {
        best = {kib * 1024, "MemAvailable in /proc/meminfo"};
        break;
      }
      meminfo.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
    }
  }
  std::ifstream groups("/proc/self/cgroup");
  for (std::string line; std::getline(groups, line);) {
    const auto a = line.find(':'), b = line.find(':', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    const std::string controllers = line.substr(a + 1, b - a - 1), path = line.substr(b + 1);
    if (controllers.empty()) {  // v2: every level from this group up to the root may limit it
      for (fs::path dir = fs::path("/sys/fs/cgroup") / fs::path(path).relative_path();; dir = dir.parent_path()) {
        consider(best, read_number(dir / "memory.max"), read_number(dir / "memory.current"),
                 "cgroup v2 memory.max of " + dir.string());
        if (dir == "/sys/fs/cgroup" || dir.string().size() <= std::string("/sys/fs/cgroup").size()) break;
      }
    } else if (("," + controllers + ",").find(",memory,") != std::string::npos) {  // v1
      for (const fs::path& dir : {fs::path("/sys/fs/cgroup/memory") / fs::path(path).relative_path(),
                                 fs::path("/sys/fs/cgroup/memory")})
        consider(best, read_number(dir / "memory.limit_in_bytes"), read_number(dir / "memory.usage_in_bytes"),
                 "cgroup v1 memory.limit_in_bytes of " + dir.string());
    }
  }
  return best;
}

std::uint64_t estimated_peak_bytes(std::size_t grains) {
  return kBaseBytes + kBytesPerGrain * static_cast<std::uint64_t>(grains);
}

std::string format_bytes(std::uint64_t bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double v = static_cast<double>(bytes);
  int u = 0;
  while (v >= 1024.0 && u < 4) v /= 1024.0, ++u;
  char buf[32];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.2f %s", v, units[u]);
  return buf;
}

std::uint64_t parse_memory_size(const std::string& text, const std::string& what) {
  const auto bad = [&]() {
    return InputError(what + " '" + text + "': expected a size in bytes > 0, e.g. 2G, 512M, 64k or 1000000 " +
                      "(k, M, G, T: powers of 1024)");
  };
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end == text.c_str() || !(v > 0.0) || !std::isfinite(v)) throw bad();
  std::string unit(end);
  double scale = 1.0;
  if (!unit.empty()) {
    const std::string units = "kMGT";
    const auto u = units.find(static_cast<char>(unit[0] == 'K' ? 'k' : unit[0]));
    if (u != std::string::npos) {
      scale = std::pow(1024.0, static_cast<double>(u + 1));
      unit.erase(0, 1);
      if (unit == "iB" || unit == "B") unit.clear();
    } else if (unit == "B") {
      unit.clear();
    }
  }
  if (!unit.empty() || v * scale > 1.8e19) throw bad();
  return static_cast<std::uint64_t>(v * scale);
}

void require_memory(const std::string& job, std::size_t grains, std::uint64_t limit_bytes,
                    const std::string& limit_source) {
  const AvailableMemory available =
      limit_bytes > 0 ? AvailableMemory{limit_bytes, limit_source} : available_memory();
  const std::uint64_t need = estimated_peak_bytes(grains);
  if (need <= available.bytes) return;
  throw InputError(job + " job of " + std::to_string(grains) + " grains needs about " + format_bytes(need) +
                   " of memory (" + format_bytes(kBaseBytes) + " + " + std::to_string(kBytesPerGrain) +
                   " bytes per grain), more than the " + format_bytes(available.bytes) + " available (" +
                   available.source + "); use fewer grains, a machine with more memory, or --max-memory SIZE " +
                   "to set the limit yourself");
}

}  // namespace grainlab
