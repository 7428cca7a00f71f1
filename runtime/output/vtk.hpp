#pragma once
/// @file vtk.hpp
/// @brief ParaView files without libVTK: VTK XML PolyData (.vtp, binary arrays appended raw and
/// zlib-compressed, as ParaView's own writer does; doubles exact) for particles (points with radius, id,
/// velocity), contacts (line cells with normal-force magnitude and force vector) and triangle meshes (walls), and
/// a .pvd collection tying frames to times. Every file is written atomically (temp file + rename), so ParaView
/// never reads half a file.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/vec3.hpp"

namespace grainlab {
class ParticleStore;
class MeshWalls;
struct TriangleMesh;
struct GrainState;
struct ContactList;
}  // namespace grainlab

namespace grainlab::vtk {

/// Particles as points, each also a vertex cell (so every ParaView representation shows them); point data
/// `radius` (m), `id` (stable id), `velocity` (m/s, 3 components). Use the "Point Gaussian" representation with
/// `radius` as scale array to see spheres.
void write_particles_vtp(const std::string& path, const ParticleStore& particles);

/// Contacts as segments from centre to centre (or ball to contact point for walls).
struct ContactSegments {
  std::vector<Vec3> from, to;                        ///< end points, m
  std::vector<double> normal_force;                  ///< |F_n| per contact, N
  std::vector<Vec3> force;                           ///< contact force vector (on `to`), N
  std::vector<std::array<std::uint32_t, 2>> ids;     ///< optional: particle ids of each pair (empty: not written)
};
/// The ball–ball contacts of a snapshot as segments between grain centres, with their ids.
ContactSegments ball_contact_segments(const GrainState& grains, const ContactList& contacts);
/// Line cells with cell data `normal_force` and `force` (and `ids`, 2 components, if given). Throws
/// std::invalid_argument when the column lengths differ.
void write_contacts_vtp(const std::string& path, const ContactSegments& contacts);

/// A triangle mesh: cell data `normal` (the stored normal, or the winding normal) and `piece`. Throws
/// std::invalid_argument for a triangle index out of range.
void write_mesh_vtp(const std::string& path, const TriangleMesh& mesh);
/// The mesh walls at their current positions: triangles with cell data `normal` and `piece` (= wall index).
void write_walls_vtp(const std::string& path, const MeshWalls& walls);

/// One dataset of a .pvd collection: `file` relative to the .pvd's folder; `part` separates datasets of one
/// time (e.g. 0 particles, 1 contacts, 2 walls).
struct PvdEntry {
  double time = 0.0;  ///< s
  std::string file;
  int part = 0;
};
/// The collection file; rewrite it after each frame so that it is valid while a run goes on.
void write_pvd(const std::string& path, const std::vector<PvdEntry>& entries);

}  // namespace grainlab::vtk
