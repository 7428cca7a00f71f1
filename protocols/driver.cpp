#include "protocols/driver.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "runtime/errors.hpp"

namespace grainlab {

namespace fs = std::filesystem;

Trigger Trigger::periodic(std::uint64_t period) {
  return Trigger([period](std::uint64_t step) { return period > 0 && step % period == 0; });
}

Trigger Trigger::when(std::function<bool()> condition) {
  return Trigger([c = std::move(condition)](std::uint64_t) { return c(); });
}

Trigger operator||(Trigger a, Trigger b) {
  return Trigger([a = std::move(a), b = std::move(b)](std::uint64_t step) { return a(step) || b(step); });
}

void RunContext::write_manifest() const { write_json_file(path("manifest.json"), manifest); }

hdf5::File& RunContext::results_file() {
  if (!results_settings.write) throw std::logic_error(job + ": results_file() of a test that writes no results.h5");
  if (!results) results.emplace(create_results_file(options.out_dir, job, results_settings));
  return *results;
}

namespace {

/// The driver's side of one run: the checkpoint keeper and the endings.
class Run {
 public:
  Run(LabTest& test, RunContext& run, JobCheckpoint* checkpoint) : test_(test), run_(run), checkpoint_(checkpoint) {}

  std::string series_path() const { return run_.path("series.tsv"); }

  void save_checkpoint() {
    Simulation& sim = test_.simulation();
    if (run_.health) run_.health->check(sim, false);  // never store a state that fails the checks
    CheckpointBlobs blobs = test_.state();
    if (run_.series) blobs[test_.name() + ".series_bytes"] = file_cursor(series_path());
    if (run_.health)
      blobs["health.previous_kinetic_energy"] = BlobWriter().put(run_.health->previous_kinetic_energy()).bytes();
    checkpoint_->write(sim, blobs);
    last_checkpoint_step_ = sim.step_count();
  }

  void report_progress() {
    const Progress p = test_.progress(run_);
    const std::uint64_t step = test_.simulation().step_count();
    const double elapsed = run_.loop_seconds();
    const double left = time_left_seconds(p.fraction, fraction_at_start_, 1.0, elapsed);
    run_.status.step = step;
    run_.status.progress = p.fraction;
    run_.status.seconds_left = left;
    run_.reporter.report(run_.status);
    char buf[96];
    std::snprintf(buf, sizeof buf, "  %.0f steps/s  time left %s",
                  static_cast<double>(step - run_.loop_first_step) / elapsed, format_duration(left).c_str());
    run_.reporter.print(p.line + buf);
  }

  /// The stepping loop; returns an exit code when the run stops on request, nothing when it reaches finish().
  std::optional<int> loop() {
    Simulation& sim = test_.simulation();
    const Trigger records = test_.record_trigger();
    run_.loop_started = JobClock::now();
    run_.loop_first_step = sim.step_count();
    fraction_at_start_ = test_.progress(run_).fraction;
    while (!test_.finished()) {
      if (checkpoint_ && test_.out_of_time(run_)) {
        save_checkpoint();  // before the closing records: a rerun continues from here
        break;
      }
      test_.step(run_);
      if (run_.health) run_.health->after_step(sim);
      if (records(sim.step_count())) test_.record(run_);
      if (checkpoint_ && !test_.finished()) {  // a finished run needs no checkpoint
        const CheckpointDue due = checkpoint_->due(sim.step_count());
        if (due != CheckpointDue::no) save_checkpoint();
        if (due == CheckpointDue::write_and_stop) {
          run_.status.progress = test_.progress(run_).fraction;
          run_.status.seconds_left = NAN;
          run_.manifest["steps"] = static_cast<std::int64_t>(sim.step_count());
          return checkpoint_->stop(sim, run_.manifest, run_.reporter, run_.status, run_.seconds());
        }
      }
      if (run_.reporter.due()) report_progress();
    }
    run_.status.seconds_left = NAN;  // finish() is not part of the loop's estimate
    return std::nullopt;
  }

  /// results.h5 with the run's final manifest (the text of manifest.json): with what the test wrote into it (finish),
  /// or, `keep_test_groups` false (an interruption or a failure), the root attributes and the series so far only.
  void publish_results(bool keep_test_groups) {
    if (!run_.results_settings.write) return;
    if (!keep_test_groups) run_.results.reset();  // an unpublished file is removed
    hdf5::File& f = run_.results_file();
    if (run_.series) write_results_series(f, series_path());  // this run's series.tsv, complete
    publish_results_file(f, json_text(run_.manifest));
    run_.results.reset();
  }
  /// The same after an interruption or a failure, which it must not hide: a refusal to write is only reported.
  void publish_results_after_stop() noexcept {
    try {
      publish_results(false);
    } catch (const std::exception& e) {
      run_.results.reset();
      std::fprintf(stderr, "[%s] results.h5 not written: %s\n", test_.name().c_str(), e.what());
    }
  }

  /// Manifest, status.json and the exit code of an ending.
  int end(const Ending& e, const Simulation* sim) {
    run_.manifest["status"] = e.status;
    run_.manifest["exit_reason"] = e.reason;
    if (sim) run_.manifest["state_hash"] = hex64(sim->state_hash());
    run_.manifest["peak_resident_bytes"] = static_cast<std::int64_t>(peak_resident_bytes());
    run_.manifest["wall_seconds"] = run_.seconds();
    run_.manifest["finished_utc"] = utc_timestamp();
    // results.h5 before manifest.json: a kill in between leaves a run that is not finished on disk, which a rerun
    // completes (the other order could leave a finished run without its results.h5).
    publish_results(true);
    run_.write_manifest();
    run_.status.state = e.status;
    if (sim) run_.status.step = sim->step_count();
    if (e.criterion_reached) run_.status.progress = 1.0;
    run_.status.last_error = e.criterion_reached ? "" : e.reason;
    run_.reporter.report(run_.status);
    if (!e.line.empty()) std::fprintf(stderr, "%s\n", e.line.c_str());
    if (e.criterion_reached) {
      if (checkpoint_) checkpoint_->remove();  // the finished run does not need it
      return 0;
    }
    std::fprintf(stderr, "[%s] protocol criterion not reached: %s\n", test_.name().c_str(), e.reason.c_str());
    return 4;  // the checkpoint stays: a rerun ends the same way without recomputing
  }

  void record_failure(const std::exception& error) {
    run_.status.seconds_left = NAN;
    if (last_checkpoint_step_ > 0) {
      run_.manifest["checkpoint_step"] = static_cast<std::int64_t>(last_checkpoint_step_);
      std::fprintf(stderr, "[%s] the last good checkpoint (step %llu) is kept in %s\n", test_.name().c_str(),
                   static_cast<unsigned long long>(last_checkpoint_step_), checkpoint_->path().c_str());
    }
    grainlab::record_failure(run_.options.out_dir, run_.manifest, run_.reporter, run_.status, error, run_.seconds());
  }

  void note_resumed_checkpoint(std::uint64_t step) { last_checkpoint_step_ = step; }

 private:
  LabTest& test_;
  RunContext& run_;
  JobCheckpoint* checkpoint_;
  std::uint64_t last_checkpoint_step_ = 0;
  double fraction_at_start_ = 0.0;
};

}  // namespace

int drive(LabTest& test, ConfigReader& cfg, const JobOptions& opt) {
  cfg.reject_unknown_keys();
  if (opt.check_only) return 0;  // `grainlab run --check`: every input read and valid, nothing written
  require_job_memory(test.name(), test.grains(), opt);
  if (report_if_finished(opt.out_dir, cfg)) return 0;
  const std::string job = test.name();
  const RunSettings& settings = test.run_settings();
  const std::vector<SeriesColumn>& columns = settings.series;
  const std::string series_path = opt.out_dir + "/series.tsv";

  // An unfinished run directory with a checkpoint resumes from it (validated before anything is written).
  std::optional<JobCheckpoint> checkpoint;
  std::unique_ptr<Checkpoint> previous;
  if (!settings.inputs.empty()) {
    checkpoint.emplace(job, opt.out_dir, settings.checkpoint, settings.inputs);
    previous = checkpoint->read_previous(cfg.source());
  }
  // A saved state this build cannot read: the message also names the build that wrote the checkpoint.
  const auto reading_previous = [&](auto&& read) {
    try {
      return read();
    } catch (const InputError& e) {
      throw InputError(e.what() + checkpoint->other_writer_note(*previous));
    }
  };
  if (previous) {
    reading_previous([&] {
      test.check_resumable(*previous, checkpoint->path());
      if (!columns.empty())
        truncate_to_cursor(series_path, checkpoint->blob(*previous, job + ".series_bytes"), checkpoint->path());
    });
  }

  write_resolved_config(cfg, opt.out_dir);
  RunContext run(opt, job, settings.progress_interval);
  run.job = job;
  run.results_settings = settings.results;
  run.manifest = start_manifest(job, cfg, opt);
  test.describe(run.manifest);
  run.write_manifest();
  run.reporter.set_status_file(run.path("status.json"));
  run.status.stage = job;
  run.reporter.report(run.status);
  if (settings.health) run.health.emplace(*settings.health, job);
  Run driver(test, run, checkpoint ? &*checkpoint : nullptr);
  try {
    if (previous) {
      const std::uint64_t step = previous->simulation.step_count();
      run.resumed = true;
      if (run.health)
        run.health->set_previous_kinetic_energy(
            BlobReader(checkpoint->blob(*previous, "health.previous_kinetic_energy"), checkpoint->path())
                .get<double>());
      Resumed resumed(*previous, *checkpoint);
      if (const auto failed = reading_previous([&] { return test.start(run, &resumed); }))
        return driver.end(*failed, nullptr);
      previous.reset();
      if (!columns.empty())
        run.series = std::make_unique<SeriesWriter>(SeriesWriter::append(series_path, columns.size()));
      run.manifest["resumed_from_step"] = static_cast<std::int64_t>(step);
      run.reporter.print("resuming at step " + std::to_string(step) + " from " + checkpoint->path());
      driver.note_resumed_checkpoint(step);
    } else {
      if (const auto failed = test.start(run, nullptr)) return driver.end(*failed, nullptr);
      if (!columns.empty()) run.series = std::make_unique<SeriesWriter>(series_path, columns);
    }
    run.write_manifest();
    if (!run.resumed && test.begin(run) && checkpoint) driver.save_checkpoint();
    if (const auto stopped = driver.loop()) {
      driver.publish_results_after_stop();
      return *stopped;
    }
    const Ending ending = test.finish(run);
    return driver.end(ending, &test.simulation());
  } catch (const StopRequested& e) {  // inside a specimen build: nothing to checkpoint, a rerun builds again
    const int code = end_interrupted(opt.out_dir, run.manifest, run.reporter, run.status, e, run.seconds());
    driver.publish_results_after_stop();
    return code;
  } catch (const std::exception& e) {
    driver.record_failure(e);
    driver.publish_results_after_stop();
    throw;
  }
}

int run_job(ConfigReader& cfg, const JobOptions& opt) {
  std::vector<std::string> kinds;
  for (const LabTestEntry& e : lab_tests()) kinds.emplace_back(e.kind);
  const std::string kind = cfg.string("job.kind", kinds.front(), kinds);
  // Every job polls a stop flag: SIGTERM/SIGINT end a run with a checkpoint, a specimen build (genesis job, or the
  // specimen phase of a lab test) without one; all exit with code 75.
  install_stop_signal_handlers();
  for (const LabTestEntry& e : lab_tests())
    if (kind == e.kind) {
      std::unique_ptr<LabTest> test = e.make(cfg);
      return drive(*test, cfg, opt);
    }
  throw InputError(cfg.source() + ": key 'job.kind': unknown kind '" + kind + "'");
}

}  // namespace grainlab
