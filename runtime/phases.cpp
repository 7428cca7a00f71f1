#include "runtime/phases.hpp"

#include <algorithm>

#include "kernels/contact_passes.hpp"
#include "runtime/parallel.hpp"

namespace grainlab {

namespace {

// One clone per instruction set: the kernel is inlined into each and vectorised for it (AVX-512: eight
// lanes and 32 registers, so the contact law spills far less; measured gain in bench/README.md).
// All clones perform the same IEEE operations (-ffp-contract=off: no FMA), so their results are identical.
// Not under ThreadSanitizer: the clones' ifunc resolvers run during relocation, before the TSan runtime is
// up, and crash the binary at start.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_THREAD__)
#define GRAINLAB_SIMD_CLONES __attribute__((target_clones("avx512f", "avx2", "default"), flatten))
#else
#define GRAINLAB_SIMD_CLONES __attribute__((flatten))
#endif

GRAINLAB_SIMD_CLONES void pass_single(const ParticleView& p, const PairListView& l, const MaterialTableView& m,
                                      const HistoryView& h, const PairResultView& r, double dt, std::uint32_t b,
                                      std::uint32_t e) {
  ball_ball_force_pass<true, false>(p, l, m, h, r, dt, b, e);
}
GRAINLAB_SIMD_CLONES void pass_single_dashpots(const ParticleView& p, const PairListView& l, const MaterialTableView& m,
                                               const HistoryView& h, const PairResultView& r, double dt,
                                               std::uint32_t b, std::uint32_t e) {
  ball_ball_force_pass<true, true>(p, l, m, h, r, dt, b, e);
}
GRAINLAB_SIMD_CLONES void pass_table(const ParticleView& p, const PairListView& l, const MaterialTableView& m,
                                     const HistoryView& h, const PairResultView& r, double dt, std::uint32_t b,
                                     std::uint32_t e) {
  ball_ball_force_pass<false, false>(p, l, m, h, r, dt, b, e);
}
GRAINLAB_SIMD_CLONES void pass_table_dashpots(const ParticleView& p, const PairListView& l, const MaterialTableView& m,
                                              const HistoryView& h, const PairResultView& r, double dt,
                                              std::uint32_t b, std::uint32_t e) {
  ball_ball_force_pass<false, true>(p, l, m, h, r, dt, b, e);
}

// The two stages of the pass (contact_passes.hpp: ball_ball_law_stage, ball_ball_sums_stage).
GRAINLAB_SIMD_CLONES void law_single(const ParticleView& p, const PairListView& l, const MaterialTableView& m,
                                     const HistoryView& h, const PairResultView& r, double* staged, double dt,
                                     std::uint32_t b, std::uint32_t e) {
  ball_ball_law_stage<true, false>(p, l, m, h, r, staged, dt, b, e);
}
GRAINLAB_SIMD_CLONES void law_single_dashpots(const ParticleView& p, const PairListView& l,
                                              const MaterialTableView& m, const HistoryView& h,
                                              const PairResultView& r, double* staged, double dt, std::uint32_t b,
                                              std::uint32_t e) {
  ball_ball_law_stage<true, true>(p, l, m, h, r, staged, dt, b, e);
}
GRAINLAB_SIMD_CLONES void law_table(const ParticleView& p, const PairListView& l, const MaterialTableView& m,
                                    const HistoryView& h, const PairResultView& r, double* staged, double dt,
                                    std::uint32_t b, std::uint32_t e) {
  ball_ball_law_stage<false, false>(p, l, m, h, r, staged, dt, b, e);
}
GRAINLAB_SIMD_CLONES void law_table_dashpots(const ParticleView& p, const PairListView& l, const MaterialTableView& m,
                                             const HistoryView& h, const PairResultView& r, double* staged,
                                             double dt, std::uint32_t b, std::uint32_t e) {
  ball_ball_law_stage<false, true>(p, l, m, h, r, staged, dt, b, e);
}

GRAINLAB_SIMD_CLONES void plane_pass(const ParticleView& p, const WallListView& l, const PlaneWall* planes,
                                     const MaterialTableView& m, const HistoryView& h, const WallResultView& r,
                                     double dt, std::uint32_t b, std::uint32_t e) {
  ball_plane_force_pass<false>(p, l, planes, m, h, r, dt, b, e);
}
GRAINLAB_SIMD_CLONES void plane_pass_dashpots(const ParticleView& p, const WallListView& l, const PlaneWall* planes,
                                              const MaterialTableView& m, const HistoryView& h,
                                              const WallResultView& r, double dt, std::uint32_t b, std::uint32_t e) {
  ball_plane_force_pass<true>(p, l, planes, m, h, r, dt, b, e);
}

GRAINLAB_SIMD_CLONES double integrate_range(const ParticleView& p, const PairResultView& pair, const WallListView& wl,
                                            const WallResultView& wr, const WallListView& ml,
                                            const WallResultView& mr, const IntegrationParams& ip, std::uint32_t b,
                                            std::uint32_t e) {
  return gather_and_integrate(p, pair, wl, wr, ml, mr, ip, b, e);
}

}  // namespace

void compute_ball_ball_forces(const ParticleView& p, const MaterialTableView& mat, bool with_dashpots,
                              bool with_records, BallBallContacts& contacts, double dt) {
  const bool single = mat.ball_materials == 1;
  const PairListView pairs = contacts.pairs();
  const HistoryView history = contacts.history.view();
  PairResultView result = contacts.results();
  if (!with_records) result.partner_load = nullptr;
  const std::size_t slab = std::max<std::size_t>(contacts.slab_balls, 1);
  const auto contacts_in = [&](std::size_t b, std::size_t e) {
    return static_cast<double>(pairs.row_begin[e] - pairs.row_begin[b]);
  };
  if (planned_threads() <= (contacts.balls() + slab - 1) / slab) {
    // One task per slab (PairListView): the slabs write disjoint load sums, so all run at once.
    auto* pass = single ? (with_dashpots ? pass_single_dashpots : pass_single)
                        : (with_dashpots ? pass_table_dashpots : pass_table);
    parallel_for_blocks(
        contacts.balls(),
        [&](std::size_t b, std::size_t e) {
          pass(p, pairs, mat, history, result, dt, static_cast<std::uint32_t>(b), static_cast<std::uint32_t>(e));
        },
        slab, contacts_in);
    return;
  }
  // More threads than slabs: the contact law over blocks of contacts, its loads staged per contact, then
  // each ball's load sums gathered from them (ball_ball_gather_sums): as many tasks as blocks, and bitwise
  // the sums of the one-stage pass, so the choice may depend on the thread count.
  auto* law = single ? (with_dashpots ? law_single_dashpots : law_single)
                     : (with_dashpots ? law_table_dashpots : law_table);
  resize_with_headroom(contacts.staged, kStagedDoubles * contacts.size());
  double* staged = contacts.staged.data();
  constexpr std::size_t kLawBlock = 256;  // contacts per task: four chunks of the pass
  parallel_for_blocks(
      contacts.size(),
      [&](std::size_t b, std::size_t e) {
        law(p, pairs, mat, history, result, staged, dt, static_cast<std::uint32_t>(b), static_cast<std::uint32_t>(e));
      },
      kLawBlock);
  const PartnerListView partners = contacts.partners();
  parallel_for_blocks(contacts.balls(), [&](std::size_t b, std::size_t e) {
    ball_ball_gather_sums(pairs, partners, staged, result, static_cast<std::uint32_t>(b),
                          static_cast<std::uint32_t>(e));
  }, kBlock / 2);
}

void compute_ball_plane_forces(const ParticleView& p, const std::vector<PlaneWall>& planes,
                               const MaterialTableView& mat, bool with_dashpots, BallWallContacts& contacts,
                               double dt) {
  auto* pass = with_dashpots ? plane_pass_dashpots : plane_pass;
  const WallListView list = contacts.view();
  const HistoryView history = contacts.history.view();
  const WallResultView result = contacts.results();
  // Blocks of one chunk of the pass (64 contacts): wall contacts are a few thousand, and each is written on
  // its own, so the block size changes the tasks, never the results.
  parallel_for_blocks(
      contacts.size(),
      [&](std::size_t b, std::size_t e) {
        pass(p, list, planes.data(), mat, history, result, dt, static_cast<std::uint32_t>(b),
             static_cast<std::uint32_t>(e));
      },
      kBlock / 4);
}

void compute_ball_mesh_forces(const ParticleView& p, const MeshWalls& meshes, const MaterialTableView& mat,
                              BallMeshContacts& contacts, double dt) {
  const WallListView list = contacts.view();
  const MeshListView mesh{contacts.facet_begin.data(), contacts.facet.data(), meshes.facets.data(),
                          meshes.vertices.data(), meshes.walls.data()};
  const HistoryView history = contacts.history.view();
  const HistoryView normals = contacts.previous_normal.view();
  const WallResultView result = contacts.results();
  FacetHit* hits = contacts.scratch_hit.data();
  double* dists = contacts.scratch_dist.data();
  parallel_for_blocks(contacts.size(), [&](std::size_t b, std::size_t e) {
    ball_mesh_force_pass(p, list, mesh, mat, history, normals, result, hits, dists, dt,
                         static_cast<std::uint32_t>(b), static_cast<std::uint32_t>(e));
  });
}

double integrate_balls(const ParticleView& p, const BallBallContacts& pairs, const BallWallContacts& walls,
                       const BallMeshContacts& meshes, const IntegrationParams& params) {
  const PairResultView res = pairs.results();
  const WallListView wl = walls.view();
  const WallResultView wres = walls.results();
  const WallListView ml = meshes.view();
  const WallResultView mres = meshes.results();
  return deterministic_reduce(
      p.count, 0.0,
      [&](std::size_t b, std::size_t e) {
        return integrate_range(p, res, wl, wres, ml, mres, params, static_cast<std::uint32_t>(b),
                               static_cast<std::uint32_t>(e));
      },
      // Half blocks: enough tasks for 64 threads at 10k balls; a maximum, so any block size gives the same.
      [](double a, double b) { return std::max(a, b); }, kBlock / 2);
}

}  // namespace grainlab
