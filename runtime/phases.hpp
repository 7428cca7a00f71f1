#pragma once
/// @file phases.hpp
/// @brief The parallel phases of one cycle, each a kernel driven over index blocks. Simulation::step()
/// calls them in the order of docs/physics.md §2.1; benchmarks call them one by one.
#include <vector>

#include "kernels/integrate.hpp"
#include "runtime/contact_store.hpp"
#include "runtime/mesh_walls.hpp"

namespace grainlab {

/// Ball–ball contact forces for every candidate pair ("contact.forces"): the per-ball load sums, overlaps
/// and history, and with `with_records` the per-contact records (partner_load) as well. Vectorised; on
/// x86-64 an AVX2 clone is chosen at load time where the CPU has it (same IEEE operations, no FMA:
/// identical results).
void compute_ball_ball_forces(const ParticleView& p, const MaterialTableView& mat, bool with_dashpots,
                              bool with_records, BallBallContacts& contacts, double dt);

/// Ball–plane contact forces for every wall candidate ("contact.walls").
void compute_ball_plane_forces(const ParticleView& p, const std::vector<PlaneWall>& planes,
                               const MaterialTableView& mat, bool with_dashpots, BallWallContacts& contacts,
                               double dt);

/// Ball–mesh contact forces for every (ball, mesh wall) candidate ("contact.meshes").
void compute_ball_mesh_forces(const ParticleView& p, const MeshWalls& meshes, const MaterialTableView& mat,
                              BallMeshContacts& contacts, double dt);

/// Gather + damping + leap-frog update of every ball ("integrate"); returns the largest squared
/// displacement since the last neighbour build, m².
double integrate_balls(const ParticleView& p, const BallBallContacts& pairs, const BallWallContacts& walls,
                       const BallMeshContacts& meshes, const IntegrationParams& params);

}  // namespace grainlab
