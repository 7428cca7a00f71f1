#include "protocols/job_common.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "grainlab/build_info.hpp"
#include "runtime/checkpoint.hpp"

namespace grainlab {

namespace fs = std::filesystem;

int run_job(ConfigReader& cfg, const JobOptions& opt) {
  const std::string kind = cfg.string("job.kind", "box", {"box", "genesis", "triaxial", "oedometer", "simple_shear"});
  // Box, genesis and triaxial jobs poll a stop flag: SIGTERM/SIGINT end box and triaxial runs with a checkpoint, a
  // genesis build (and a triaxial run's specimen build) without one; all exit with code 75. The oedometer and the
  // simple shear do not poll it yet and keep the default action (the process ends at once).
  if (kind == "box" || kind == "genesis" || kind == "triaxial") install_stop_signal_handlers();
  if (kind == "genesis") return run_genesis_job(cfg, opt);
  if (kind == "triaxial") return run_triaxial_job(cfg, opt);
  if (kind == "oedometer") return run_oedometer_job(cfg, opt);
  if (kind == "simple_shear") return run_simple_shear_job(cfg, opt);
  return run_box_job(cfg, opt);
}

std::string hex64(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

bool run_directory_finished(const std::string& dir) {
  std::ifstream in(dir + "/manifest.json");
  if (!in) return false;
  std::stringstream s;
  s << in.rdbuf();
  return s.str().find("\"status\": \"finished\"") != std::string::npos;
}

bool report_if_finished(const std::string& dir) {
  if (!run_directory_finished(dir)) return false;
  std::fprintf(stderr, "grainlab: %s holds a finished run; not recomputed (remove it or choose --out to run again)\n",
               dir.c_str());
  return true;
}

std::string config_relative_path(const ConfigReader& cfg, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute() || cfg.base_directory().empty()) return path;
  return (fs::path(cfg.base_directory()) / path).string();
}

void write_resolved_config(const ConfigReader& cfg, const std::string& dir) {
  fs::create_directories(dir);
  std::ostringstream s;
  s << "# resolved configuration of this run (defaults included), SI units\n" << cfg.resolved() << "\n";
  write_file_atomically(dir + "/config.resolved.toml", s.str());
}

JsonObject start_manifest(const std::string& job, const ConfigReader& cfg, const JobOptions& opt) {
  JsonObject m;
  m.set("status", "running")
      .set("job", job)
      .set("version", build_info::version)
      .set("build_type", build_info::build_type)
      .set("compiler", build_info::compiler)
      .set("config", cfg.source())
      .set("started_utc", utc_timestamp())
      .set("threads", static_cast<std::int64_t>(opt.threads))
      .set("units", "SI")
      .set("sign_convention", "compression positive for stresses and strains");
  return m;
}

HealthSettings read_health_settings(ConfigReader& cfg) {
  HealthSettings h;
  h.interval = static_cast<std::uint64_t>(cfg.integer("health.check_interval", 100, 0, 1000000000000));
  h.max_overlap_fraction = cfg.number("health.max_overlap_fraction", 0.5, Range::positive(), "-");
  h.timestep_margin = cfg.number("health.timestep_margin", 1.0, Range::positive(), "-");
  h.energy_growth_factor = cfg.number("health.energy_growth_factor", 100.0, Range{1.0, INFINITY, false, true}, "-");
  return h;
}

std::string format_duration(double seconds) {
  char buf[48];
  if (!(seconds >= 0.0) || seconds > 1e9) return "?";
  const auto s = static_cast<long long>(seconds + 0.5);
  if (s < 60) std::snprintf(buf, sizeof buf, "%lld s", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%lld min %02lld s", s / 60, s % 60);
  else std::snprintf(buf, sizeof buf, "%lld h %02lld min", s / 3600, (s % 3600) / 60);
  return buf;
}

bool ProgressReporter::due() {
  if (seconds_since(last_) < interval_) return false;
  last_ = JobClock::now();
  return true;
}

void ProgressReporter::print(const std::string& text) const {
  if (enabled_) std::fprintf(stderr, "[%s] %s\n", job_.c_str(), text.c_str());
}

std::string status_json(const std::string& job, const JobStatus& st, double wall_seconds) {
  JsonObject j;
  j.set("job", job)
      .set("state", st.state)
      .set("stage", st.stage)
      .set("progress", st.progress)
      .set("step", static_cast<std::int64_t>(st.step))
      .set("wall_seconds", wall_seconds)
      .set("pid", static_cast<std::int64_t>(::getpid()))
      .set("updated_utc", utc_timestamp())
      .set("last_error", st.last_error);
  return j.str();
}

void ProgressReporter::report(const JobStatus& status) const {
  if (status_path_.empty()) return;
  try {
    write_file_atomically(status_path_, status_json(job_, status, wall_seconds()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "[%s] warning: cannot write %s: %s\n", job_.c_str(), status_path_.c_str(), e.what());
  }
}

}  // namespace grainlab
