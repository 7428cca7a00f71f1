#pragma once
/// @file specimen.hpp
/// @brief Specimens as reusable artefacts: the cube-genesis settings read from a config (the genesis job and
/// every lab test in a cube read the same keys), one build call for a fixed packing friction or a target void
/// ratio, and a specimen file (a checkpoint, runtime/checkpoint.hpp, with the build's record and a fingerprint
/// of every input that fixes the specimen) so that lab tests and sweeps build each distinct specimen once.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "protocols/genesis.hpp"
#include "protocols/job_common.hpp"
#include "runtime/config.hpp"
#include "runtime/grain_size.hpp"

namespace grainlab {

/// Keys [sand] file, [genesis] and [contact] of a config (docs/config.md, "genesis").
struct CubeGenesisInputs {
  std::string sand_file;
  SandAsset sand;
  CubeGenesisSpec spec;  ///< diameters sampled from the sand's grain size distribution
  bool target_mode = false;  ///< genesis.target_void_ratio given: search μ_pack
  VoidRatioTarget target;
  double final_edge = 5e-3;  ///< expected cube edge after contraction, m (sets the grain count)
  double expected_void_ratio = 0.6;
  double scale = 1.0, truncate_low = 0.0, truncate_high = 1.0;
};

/// Consistency limits of a cube specimen: at least this many grains, and a final edge of at least this many
/// largest-grain diameters (a smaller cube cannot hold its largest grain between two walls).
constexpr std::size_t kMinGenesisGrains = 10;
constexpr double kMinEdgeOverLargestGrain = 1.0;

/// Read and validate the genesis inputs (InputError naming the file and key: ranges, ordering of paired keys,
/// grains that do not fit the vessel); `default_confining_stress` is p0 unless genesis.confining_stress is set
/// (a triaxial test prepares at its σ3).
CubeGenesisInputs read_cube_genesis_inputs(ConfigReader& cfg, double default_confining_stress);

/// A built specimen with its record.
struct SpecimenBuild {
  GenesisResult specimen;
  double packing_friction = 0.0;                  ///< μ_pack of the build kept
  bool target_mode = false, target_hit = true;    ///< target mode: |e − target| ≤ tolerance
  std::vector<std::pair<double, double>> tried;   ///< (μ_pack, e) of every build (target mode)
  bool ok() const { return specimen.ok && target_hit; }
  std::string failure() const;                    ///< why !ok(), one line
};

/// Build by boundary contraction (fixed μ_pack) or by the target-void-ratio search.
SpecimenBuild build_specimen(const CubeGenesisInputs& in, const GenesisProgress& progress = {});

/// 16 hex digits over every input that fixes the specimen (grains, seeds, stage settings, materials, target).
std::string specimen_fingerprint(const CubeGenesisInputs& in);

/// The specimen as an HDF5 artefact (crash-safe: a temporary file renamed into place): provenance attributes (sand,
/// grain size curve, seed, μ_pack, p0, e, wall stresses, coordination numbers, fingerprint), the particles
/// (`particles/id`, `position`, `radius`, `mass`), the genesis stages, and the exact state (`state/checkpoint`, a
/// checkpoint image with the build's record) from which `read_specimen` restores the Simulation bit for bit.
/// `read_specimen` throws InputError naming the file when it is not a specimen or (if `expected_fingerprint` is not
/// empty) was built from other inputs.
void write_specimen(const std::string& path, const SpecimenBuild& build, const CubeGenesisInputs& inputs);
SpecimenBuild read_specimen(const std::string& path, const std::string& expected_fingerprint = "");

/// What a run that uses a given specimen file needs of its grains before it reads the state: the seed the file was
/// built with (root attribute `seed`) and the grain diameters (/particles/radius), from which d50 and so the
/// loading rate of a given inertial number follow. InputError naming the file when it is not a specimen.
struct SpecimenOrigin {
  std::uint64_t seed = 0;
  std::vector<double> diameters;  ///< m
};
SpecimenOrigin read_specimen_origin(const std::string& path);

/// Progress of a genesis build on a job's reporter (stage, criterion, R_avg, elapsed time since t0).
GenesisProgress genesis_progress_reporter(ProgressReporter& reporter, JobClock::time_point t0);

/// The specimen's record in a manifest: μ_pack, e, relative densities (laboratory and simulated limits), wall
/// stresses and edges, steps per stage, and the search record in target mode.

/// The specimen's numbers into the manifest; returns the interior measure it recorded.
InteriorVoidRatio record_specimen(JsonObject& manifest, const SpecimenBuild& build, const SandAsset& sand);

}  // namespace grainlab
