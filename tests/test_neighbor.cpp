// Neighbour search and contact-list maintenance: cell-sort half list against the O(N²) reference,
// the Verlet (skin) criterion in a moving system, history carried across rebuilds and reordering,
// and the carry_history merge on its own.
#include "tests/test_support.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "runtime/contact_store.hpp"
#include "runtime/neighbor_search.hpp"
#include "runtime/parallel.hpp"
#include "runtime/particle_store.hpp"
#include "runtime/simulation.hpp"

using namespace grainlab;

namespace {

using Pair = std::pair<std::uint32_t, std::uint32_t>;

constexpr double kDensity = 2650.0;

// Accessors of the contact store, kept in one place: how history and results are laid out (AoS or SoA
// columns) is an implementation detail the tests should not depend on elsewhere.
ContactHistory pair_history(const BallBallContacts& c, std::uint32_t k) { return c.history.at(k); }
ContactHistory wall_history(const BallWallContacts& c, std::uint32_t k) { return c.history.at(k); }
bool pair_active(const BallBallContacts& c, std::uint32_t k) { return c.overlap[k] >= 0.0; }
bool wall_active(const BallWallContacts& c, std::uint32_t k) { return c.active(k); }

/// History columns for carry_history from a list of values, and back.
HistoryColumns history_columns(const std::vector<ContactHistory>& v) {
  HistoryColumns h;
  h.resize(v.size());
  for (std::size_t k = 0; k < v.size(); ++k) store_history(h.view(), static_cast<std::uint32_t>(k), v[k]);
  return h;
}
std::vector<ContactHistory> history_values(const HistoryColumns& h, std::size_t n) {
  std::vector<ContactHistory> v;
  for (std::size_t k = 0; k < n; ++k) v.push_back(h.at(static_cast<std::uint32_t>(k)));
  return v;
}
void run_carry_history(std::uint32_t rows, const std::vector<std::uint32_t>& new_begin,
                       const std::vector<std::uint32_t>& new_key, const std::uint32_t* old_row_of,
                       const std::vector<std::uint32_t>& old_begin, const std::vector<std::uint32_t>& old_key,
                       const std::vector<ContactHistory>& old_hist, std::vector<ContactHistory>& out) {
  const HistoryColumns old_cols = history_columns(old_hist);
  HistoryColumns new_cols = history_columns(out);  // pre-filled: carry_history must overwrite every entry
  const KeyedRows old_rows{old_begin.data(), old_key.data(), old_cols.view()};
  carry_history(rows, new_begin.data(), new_key.data(), old_row_of, old_rows, new_cols.view());
  out = history_values(new_cols, out.size());
}

struct Cloud {
  std::vector<Vec3> x;
  std::vector<double> r;
};

/// Store from a cloud; with shuffle_seed != 0 the index order is a random permutation of the ids, so
/// that "sorted by id" and "sorted by index" differ.
ParticleStore make_store(const Cloud& c, unsigned shuffle_seed) {
  ParticleStore s;
  for (std::size_t k = 0; k < c.x.size(); ++k) s.add(c.x[k], c.r[k], kDensity);
  if (shuffle_seed != 0 && s.size() > 1) {
    std::vector<std::uint32_t> perm(s.size());
    std::iota(perm.begin(), perm.end(), 0u);
    std::mt19937 rng(shuffle_seed);
    std::shuffle(perm.begin(), perm.end(), rng);
    s.permute(perm);
  }
  return s;
}

/// Random polydisperse cloud in a cube sized for a nominal solid fraction (overlaps allowed).
/// ratio 1: monodisperse (equal radii, the id tie-break decides ownership); ratio 2: uniform in
/// [r0, 2 r0]; ratio 8: a few large (8 r0) among many small (r0).
Cloud random_cloud(std::uint32_t n, int ratio, unsigned seed, double solid_fraction = 0.5) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double r0 = 1.0e-3;
  Cloud c;
  double volume = 0.0;
  for (std::uint32_t k = 0; k < n; ++k) {
    double r = r0;
    if (ratio == 2) r = r0 * (1.0 + u(rng));
    if (ratio == 8) r = u(rng) < 0.03 ? 8.0 * r0 : r0;
    c.r.push_back(r);
    volume += 4.0 / 3.0 * kPi * r * r * r;
  }
  const double edge = std::cbrt(volume / solid_fraction);
  for (std::uint32_t k = 0; k < n; ++k) c.x.push_back({edge * u(rng), edge * u(rng), edge * u(rng)});
  return c;
}

bool ranks_below_ref(const ParticleStore& s, std::uint32_t j, std::uint32_t i) {
  return s.radius[j] < s.radius[i] || (s.radius[j] == s.radius[i] && s.id[j] < s.id[i]);
}

/// Independent reference (does not use the library's brute_force_pairs): every unordered pair with centre
/// distance < R_i + R_j + skin, as (owner, partner) with the owner of larger (radius, id).
std::vector<Pair> reference_pairs(const ParticleStore& s, double skin) {
  std::vector<Pair> out;
  const std::uint32_t n = s.size();
  for (std::uint32_t a = 0; a < n; ++a)
    for (std::uint32_t b = a + 1; b < n; ++b) {
      const bool a_owns = ranks_below_ref(s, b, a);
      const std::uint32_t i = a_owns ? a : b, j = a_owns ? b : a;
      const double dx = s.x[j] - s.x[i], dy = s.y[j] - s.y[i], dz = s.z[j] - s.z[i];
      const double cut = s.radius[i] + s.radius[j] + skin;
      if (dx * dx + dy * dy + dz * dz < cut * cut) out.emplace_back(i, j);
    }
  std::sort(out.begin(), out.end());
  return out;
}

/// Bin + build + transpose, and check every structural property of the lists against the references.
/// Returns the number of pairs found.
std::size_t check_pair_lists(const ParticleStore& store, double skin) {
  const ParticleView pv = store.view();
  const std::uint32_t n = store.size();
  CellGrid grid;
  bin_particles(pv, skin, grid);

  // Grid: every particle binned exactly once, cells contiguous.
  const auto cells = static_cast<std::size_t>(grid.nx * grid.ny * grid.nz);
  REQUIRE(grid.cell_begin.size() == cells + 1);
  REQUIRE(grid.cell_begin.front() == 0u);
  REQUIRE(grid.cell_begin.back() == n);
  REQUIRE(std::is_sorted(grid.cell_begin.begin(), grid.cell_begin.end()));
  {
    std::vector<std::uint32_t> seen(grid.cell_particles);
    std::sort(seen.begin(), seen.end());
    std::vector<std::uint32_t> all(n);
    std::iota(all.begin(), all.end(), 0u);
    REQUIRE(seen == all);
  }
  {
    const CellGridView gv = grid.view();
    std::size_t wrong_cell = 0;
    for (std::size_t c = 0; c < cells; ++c)
      for (std::uint32_t k = grid.cell_begin[c]; k < grid.cell_begin[c + 1]; ++k)
        if (cell_of(gv, position(pv, grid.cell_particles[k])) != c) ++wrong_cell;
    CHECK(wrong_cell == 0);
  }

  BallBallContacts c;
  build_pair_rows(pv, grid, skin, c);
  REQUIRE(c.row_begin.size() == n + 1u);
  REQUIRE(c.row_begin.front() == 0u);
  REQUIRE(c.row_begin.back() == c.partner.size());
  REQUIRE(std::is_sorted(c.row_begin.begin(), c.row_begin.end()));
  REQUIRE(c.owner.size() == c.partner.size());

  std::size_t owner_mismatch = 0, unsorted = 0, bad_rank = 0;
  std::vector<Pair> got;
  got.reserve(c.partner.size());
  for (std::uint32_t i = 0; i < n; ++i)
    for (std::uint32_t k = c.row_begin[i]; k < c.row_begin[i + 1]; ++k) {
      if (c.owner[k] != i) ++owner_mismatch;
      // Strictly ascending partner ids: sorted and free of duplicates.
      if (k > c.row_begin[i] && !(store.id[c.partner[k - 1]] < store.id[c.partner[k]])) ++unsorted;
      if (!ranks_below_ref(store, c.partner[k], i)) ++bad_rank;
      got.emplace_back(i, c.partner[k]);
    }
  CHECK(owner_mismatch == 0);
  CHECK(unsorted == 0);
  CHECK(bad_rank == 0);
  std::sort(got.begin(), got.end());

  auto library_ref = brute_force_pairs(pv, skin);
  std::sort(library_ref.begin(), library_ref.end());
  const std::vector<Pair> own_ref = reference_pairs(store, skin);
  CHECK(library_ref == own_ref);
  if (got != own_ref) {
    std::vector<Pair> missing, extra;
    std::set_difference(own_ref.begin(), own_ref.end(), got.begin(), got.end(), std::back_inserter(missing));
    std::set_difference(got.begin(), got.end(), own_ref.begin(), own_ref.end(), std::back_inserter(extra));
    INFO("pairs: reference " << own_ref.size() << ", cell search " << got.size() << ", missing " << missing.size()
                             << ", extra " << extra.size());
    if (!missing.empty()) INFO("first missing (owner, partner) = (" << missing[0].first << ", " << missing[0].second << ")");
    CHECK(got == own_ref);
  }

  // Partner-side transpose: row j lists, ascending, exactly the contacts whose partner is j.
  build_partner_rows(n, c);
  REQUIRE(c.partner_row_begin.size() == n + 1u);
  REQUIRE(c.partner_row_begin.front() == 0u);
  REQUIRE(c.partner_row_begin.back() == c.partner.size());
  REQUIRE(c.partner_contact.size() == c.partner.size());
  std::size_t transpose_bad = 0;
  std::vector<std::uint32_t> hits(c.partner.size(), 0);
  for (std::uint32_t j = 0; j < n; ++j) {
    for (std::uint32_t k = c.partner_row_begin[j]; k < c.partner_row_begin[j + 1]; ++k) {
      const std::uint32_t contact = c.partner_contact[k];
      if (contact >= c.partner.size() || c.partner[contact] != j) { ++transpose_bad; continue; }
      if (k > c.partner_row_begin[j] && !(c.partner_contact[k - 1] < contact)) ++transpose_bad;
      ++hits[contact];
    }
  }
  CHECK(transpose_bad == 0);
  CHECK(std::all_of(hits.begin(), hits.end(), [](std::uint32_t h) { return h == 1; }));
  // Beyond eight threads the transpose runs in tasks over partner ranges: the very same rows.
  {
    const std::vector<std::uint32_t> serial_begin = c.partner_row_begin, serial_contact = c.partner_contact;
    const ThreadLimit many(16);
    REQUIRE(available_threads() == 16u);
    build_partner_rows(n, c);
    CHECK(c.partner_row_begin == serial_begin);
    CHECK(c.partner_contact == serial_contact);
  }

  return got.size();
}

/// The cell edge exactly as bin_particles computes it when no enlargement is needed (N < one reduce block).
double expected_cell_size(const ParticleStore& s, double skin) {
  double sum = 0.0;
  for (double r : s.radius) sum += r;
  return 2.0 * (sum / s.size()) + skin;
}

}  // namespace

TEST_CASE("cell-sort half list equals the O(N^2) reference on random polydisperse sets", "[neighbor]") {
  const double r0 = 1.0e-3;
  std::size_t total_pairs = 0;
  for (int ratio : {1, 2, 8}) {
    for (std::uint32_t n : {1u, 2u, 3u, 7u, 50u, 400u, 1500u, 3000u}) {
      const std::vector<unsigned> seeds = n >= 1500 ? std::vector<unsigned>{11u} : std::vector<unsigned>{1u, 2u, 3u};
      for (unsigned seed : seeds) {
        for (double skin : {0.1 * r0, 0.7 * r0}) {
          INFO("ratio " << ratio << ":1, N = " << n << ", seed " << seed << ", skin " << skin);
          const Cloud cloud = random_cloud(n, ratio, seed * 7919u + n + static_cast<unsigned>(ratio));
          total_pairs += check_pair_lists(make_store(cloud, seed), skin);
        }
      }
    }
  }
  CHECK(total_pairs > 10000);  // the sets are dense enough to exercise the search
}

TEST_CASE("half list with rows longer than a block's search buffer equals the O(N^2) reference", "[neighbor]") {
  // One ball of radius 30 r0 in a dense crowd of small ones, two of them large enough to reach all: rows of
  // thousands of partners overflow the block buffer (kBlock × 8 entries) and are searched again after growing.
  const double r0 = 1.0e-3;
  Cloud c;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  c.x.push_back({0.0, 0.0, 0.0});
  c.r.push_back(30.0 * r0);
  c.x.push_back({1.0e-3, 0.0, 0.0});
  c.r.push_back(29.0 * r0);
  while (c.x.size() < 4000) {
    const Vec3 q{34.0 * r0 * u(rng), 34.0 * r0 * u(rng), 34.0 * r0 * u(rng)};
    if (norm(q) < 33.0 * r0) {
      c.x.push_back(q);
      c.r.push_back(r0 * (0.8 + 0.4 * (u(rng) + 1.0) / 2.0));
    }
  }
  const ParticleStore store = make_store(c, 3);
  const std::size_t pairs = check_pair_lists(store, 0.5 * r0);
  const std::uint32_t big = store.index_of_id[0];
  BallBallContacts lists;
  CellGrid grid;
  bin_particles(store.view(), 0.5 * r0, grid);
  build_pair_rows(store.view(), grid, 0.5 * r0, lists);
  CHECK(lists.row_begin[big + 1] - lists.row_begin[big] > 2048u);  // the crowded row really overflowed
  CHECK(pairs > 4000u);
}

TEST_CASE("parallel key sort and count scan equal std::sort and a serial scan at task boundaries and thread counts",
          "[neighbor]") {
  std::mt19937_64 rng(7);
  // Around the sort's runs (1024 keys) and merge widths, and the scan's blocks (kReduceBlock entries).
  for (const std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{2}, std::size_t{1023}, std::size_t{1024},
                              std::size_t{1025}, std::size_t{2047}, std::size_t{3072}, std::size_t{5001},
                              std::size_t{70000}}) {
    std::vector<std::uint64_t> keys(n);
    std::vector<std::uint32_t> counts(n);
    for (std::size_t i = 0; i < n; ++i) {
      keys[i] = (rng() % 4096) << 32 | i;  // unique, as the cell keys are; many equal cells
      counts[i] = static_cast<std::uint32_t>(rng() % 9);
    }
    std::vector<std::uint64_t> expected = keys;
    std::sort(expected.begin(), expected.end());
    std::vector<std::uint32_t> expected_offsets(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i) expected_offsets[i + 1] = expected_offsets[i] + counts[i];
    for (const std::size_t threads : {1, 2, 4}) {
      const ThreadLimit limit(threads);
      std::vector<std::uint64_t> sorted = keys;
      parallel_sort_keys(sorted);
      std::vector<std::uint32_t> offsets;
      exclusive_scan_counts(counts, offsets);
      INFO("n = " << n << ", threads = " << threads);
      CHECK(sorted == expected);
      CHECK(offsets == expected_offsets);
    }
  }
}

TEST_CASE("half list on degenerate inputs", "[neighbor]") {
  const double r0 = 1.0e-3;
  const double skin = 0.1 * r0;

  SECTION("centres on cell faces: lattice at multiples of the cell edge, polydisperse") {
    for (unsigned seed : {1u, 2u, 3u}) {
      std::mt19937_64 rng(seed);
      std::uniform_real_distribution<double> u(0.5, 1.5);
      Cloud c;
      const int m = 8;
      for (int k = 0; k < m * m * m; ++k) c.r.push_back(r0 * u(rng));
      // The cell edge depends on the radius sum in index order: probe with the same permutation.
      ParticleStore probe = make_store({std::vector<Vec3>(c.r.size()), c.r}, seed);
      const double h = expected_cell_size(probe, skin);
      for (int k = 0; k < m * m * m; ++k)
        c.x.push_back({(k % m) * h, ((k / m) % m) * h, (k / (m * m)) * h});
      ParticleStore s = make_store(c, seed);
      CellGrid g;
      bin_particles(s.view(), skin, g);
      REQUIRE(g.cell_size == h);  // otherwise the lattice would not sit on the faces
      REQUIRE(g.lo.x == 0.0);
      CHECK(check_pair_lists(s, skin) > 100);
    }
  }
  SECTION("centres on cell faces and cell centres: lattice at half the cell edge") {
    Cloud c;
    const int m = 9;
    for (int k = 0; k < m * m * m; ++k) c.r.push_back(r0);
    ParticleStore probe = make_store({std::vector<Vec3>(c.r.size()), c.r}, 0);
    const double h = expected_cell_size(probe, skin);
    for (int k = 0; k < m * m * m; ++k)
      c.x.push_back({(k % m) * 0.5 * h, ((k / m) % m) * 0.5 * h, (k / (m * m)) * 0.5 * h});
    ParticleStore s = make_store(c, 5);
    CellGrid g;
    bin_particles(s.view(), skin, g);
    REQUIRE(g.cell_size == h);
    CHECK(check_pair_lists(s, skin) > 1000);
  }
  SECTION("monodisperse lattice at exactly the cut-off distance (2R + skin = cell edge)") {
    Cloud c;
    const int m = 7;
    for (int k = 0; k < m * m * m; ++k) {
      c.r.push_back(r0);
      c.x.push_back({(k % m) * (2 * r0 + skin), ((k / m) % m) * (2 * r0 + skin), (k / (m * m)) * (2 * r0 + skin)});
    }
    check_pair_lists(make_store(c, 9), skin);  // borderline distances: both sides must agree bit for bit
  }
  SECTION("all particles in one cell") {
    for (int ratio : {1, 2, 8}) {
      Cloud c = random_cloud(60, ratio, 17u + static_cast<unsigned>(ratio));
      // Squeeze into a cube of edge 1.1 r0: smaller than the cell edge (>= 2 r0 + skin), and every pair
      // is within the cut-off (diagonal 1.9 r0 < 2 r0).
      std::mt19937_64 rng(3);
      std::uniform_real_distribution<double> u(0.0, 1.1 * r0);
      for (Vec3& x : c.x) x = {u(rng), u(rng), u(rng)};
      ParticleStore s = make_store(c, 4);
      CellGrid g;
      bin_particles(s.view(), skin, g);
      CHECK(g.nx * g.ny * g.nz == 1);
      CHECK(check_pair_lists(s, skin) == 60u * 59u / 2u);
    }
  }
  SECTION("a line of particles") {
    for (int ratio : {1, 2, 8}) {
      Cloud c = random_cloud(500, ratio, 23u + static_cast<unsigned>(ratio));
      std::mt19937_64 rng(ratio);
      std::uniform_real_distribution<double> u(0.0, 300.0 * r0);
      for (Vec3& x : c.x) x = {u(rng), 0.25 * r0, 0.25 * r0};
      ParticleStore s = make_store(c, 6);
      CellGrid g;
      bin_particles(s.view(), skin, g);
      CHECK(g.ny == 1);
      CHECK(g.nz == 1);
      CHECK(check_pair_lists(s, skin) > 500);
      // The same line along a diagonal.
      for (std::uint32_t i = 0; i < s.size(); ++i) s.y[i] = s.z[i] = s.x[i];
      CHECK(check_pair_lists(s, skin) > 100);
    }
  }
  SECTION("coincident centres") {
    // Two equal balls at the same point, alone and inside a random set.
    Cloud two{{{0.1, 0.2, 0.3}, {0.1, 0.2, 0.3}}, {r0, r0}};
    CHECK(check_pair_lists(make_store(two, 0), skin) == 1u);
    CHECK(check_pair_lists(make_store(two, 1), skin) == 1u);
    Cloud unequal{{{0.1, 0.2, 0.3}, {0.1, 0.2, 0.3}}, {r0, 3 * r0}};
    CHECK(check_pair_lists(make_store(unequal, 0), skin) == 1u);
    Cloud c = random_cloud(300, 2, 31);
    for (std::size_t k = 0; k + 1 < c.x.size(); k += 10) c.x[k + 1] = c.x[k];
    check_pair_lists(make_store(c, 2), skin);
    // Everything at one point: every pair is a candidate.
    Cloud heap = random_cloud(80, 8, 37);
    for (Vec3& x : heap.x) x = {1.0, 1.0, 1.0};
    CHECK(check_pair_lists(make_store(heap, 3), skin) == 80u * 79u / 2u);
  }
  SECTION("a single particle and a far-away outlier (enlarged cells)") {
    Cloud one{{{0.5, 0.5, 0.5}}, {r0}};
    CHECK(check_pair_lists(make_store(one, 0), skin) == 0u);
    Cloud c = random_cloud(700, 2, 41);
    c.x.push_back({10.0, -5.0, 3.0});
    c.r.push_back(r0);
    ParticleStore s = make_store(c, 8);
    CellGrid g;
    bin_particles(s.view(), skin, g);
    CHECK(static_cast<double>(g.nx * g.ny * g.nz) <= 2.0 * s.size() + 64.0);
    check_pair_lists(s, skin);
  }
}

namespace {

/// A gas of polydisperse balls with random velocities in a box of six inward-moving planes, under gravity.
Simulation make_gas(std::uint32_t per_axis, unsigned seed, std::uint32_t reorder_interval) {
  const double r0 = 1.0e-3;
  const double a = 2.6 * r0;  // lattice spacing
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> ur(0.7, 1.2);
  struct Ball { Vec3 x, v; double r; };
  std::vector<Ball> balls;
  for (std::uint32_t i = 0; i < per_axis; ++i)
    for (std::uint32_t j = 0; j < per_axis; ++j)
      for (std::uint32_t k = 0; k < per_axis; ++k)
        balls.push_back({{(i + 0.5) * a + 0.1 * r0 * u(rng), (j + 0.5) * a + 0.1 * r0 * u(rng), (k + 0.5) * a + 0.1 * r0 * u(rng)},
                         {0.5 * u(rng), 0.5 * u(rng), 0.5 * u(rng)},
                         r0 * ur(rng)});
  std::shuffle(balls.begin(), balls.end(), rng);  // ids unrelated to space
  ParticleStore store;
  for (const Ball& b : balls) store.add(b.x, b.r, kDensity);
  for (std::uint32_t k = 0; k < store.size(); ++k) {
    store.vx[k] = balls[k].v.x;
    store.vy[k] = balls[k].v.y;
    store.vz[k] = balls[k].v.z;
  }
  MaterialTable mat;
  MaterialPair bb;
  bb.kn = 1.0e3;
  bb.ks = 2.0e2;
  bb.friction = 0.3;
  bb.rolling_friction = 0.1;
  MaterialPair bw = bb;
  bw.rolling_friction = 0.0;
  mat.ball_ball = {bb};
  mat.ball_wall = {bw};
  SimulationSettings set;
  set.timestep = 2.0e-5;
  set.local_damping = 0.0;
  set.gravity = {0.0, 0.0, -9.81};
  set.skin = 0.1 * r0;
  set.reorder_interval = reorder_interval;
  Simulation sim(std::move(store), mat, set);
  const double L = per_axis * a;
  const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const Vec3& e : axes) {
    sim.add_plane(Vec3{}, e, 0.3 * e);
    sim.add_plane(L * e, -1.0 * e, -0.3 * e);
  }
  return sim;
}

struct Snapshot {
  std::vector<Vec3> x;      // by id
  std::vector<double> r;    // by id
  std::vector<PlaneWall> planes;
};

Snapshot snapshot(const Simulation& sim) {
  const ParticleStore& p = sim.particles();
  Snapshot s;
  s.x.resize(p.size());
  s.r.resize(p.size());
  for (std::uint32_t i = 0; i < p.size(); ++i) {
    s.x[p.id[i]] = {p.x[i], p.y[i], p.z[i]};
    s.r[p.id[i]] = p.radius[i];
  }
  for (std::uint32_t w = 0; w < sim.wall_count(); ++w) s.planes.push_back(sim.plane(w));
  return s;
}

/// Overlapping ball pairs (id_owner, id_partner) of a snapshot, computed as the force pass does.
std::vector<Pair> overlapping_pairs(const Snapshot& s) {
  std::vector<Pair> out;
  const auto n = static_cast<std::uint32_t>(s.x.size());
  for (std::uint32_t a = 0; a < n; ++a)
    for (std::uint32_t b = a + 1; b < n; ++b) {
      const bool b_owns = s.r[a] < s.r[b] || (s.r[a] == s.r[b] && a < b);
      const std::uint32_t i = b_owns ? b : a, j = b_owns ? a : b;
      const double rsum = s.r[i] + s.r[j];
      if (norm2(s.x[j] - s.x[i]) < rsum * rsum) out.emplace_back(i, j);
    }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<Pair> overlapping_wall_pairs(const Snapshot& s) {
  std::vector<Pair> out;
  for (std::uint32_t b = 0; b < s.x.size(); ++b)
    for (std::uint32_t w = 0; w < s.planes.size(); ++w)
      if (s.r[b] - dot(s.x[b] - s.planes[w].point, s.planes[w].normal) >= 0.0) out.emplace_back(b, w);
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

TEST_CASE("Verlet criterion: no contact is missed between rebuilds", "[neighbor]") {
  for (std::uint32_t reorder : {8u, 1u, 0u}) {
    INFO("reorder_interval " << reorder);
    Simulation sim = make_gas(8, 100 + reorder, reorder);
    const std::uint64_t steps = 400;
    std::size_t missed = 0, spurious = 0, wall_missed = 0, wall_spurious = 0, contact_steps = 0, wall_steps = 0;
    std::uint64_t first_bad_step = 0;
    for (std::uint64_t s = 0; s < steps; ++s) {
      const Snapshot before = snapshot(sim);  // the force pass of this step sees these positions
      sim.step();
      const ParticleStore& p = sim.particles();
      const BallBallContacts& bc = sim.ball_contacts();
      std::vector<Pair> active;
      for (std::uint32_t c = 0; c < bc.size(); ++c)
        if (pair_active(bc, c)) active.emplace_back(p.id[bc.owner[c]], p.id[bc.partner[c]]);
      std::sort(active.begin(), active.end());
      const std::vector<Pair> ref = overlapping_pairs(before);
      std::vector<Pair> diff;
      std::set_difference(ref.begin(), ref.end(), active.begin(), active.end(), std::back_inserter(diff));
      missed += diff.size();
      diff.clear();
      std::set_difference(active.begin(), active.end(), ref.begin(), ref.end(), std::back_inserter(diff));
      spurious += diff.size();
      contact_steps += ref.size();

      const BallWallContacts& wc = sim.wall_contacts();
      std::vector<Pair> wactive;
      for (std::uint32_t c = 0; c < wc.size(); ++c)
        if (wall_active(wc, c)) wactive.emplace_back(p.id[wc.ball[c]], wc.wall[c]);
      std::sort(wactive.begin(), wactive.end());
      const std::vector<Pair> wref = overlapping_wall_pairs(before);
      diff.clear();
      std::set_difference(wref.begin(), wref.end(), wactive.begin(), wactive.end(), std::back_inserter(diff));
      wall_missed += diff.size();
      diff.clear();
      std::set_difference(wactive.begin(), wactive.end(), wref.begin(), wref.end(), std::back_inserter(diff));
      wall_spurious += diff.size();
      wall_steps += wref.size();
      if ((missed || spurious || wall_missed || wall_spurious) && first_bad_step == 0) first_bad_step = s + 1;
    }
    INFO("first step with a difference: " << first_bad_step << "; rebuilds " << sim.rebuild_count());
    CHECK(missed == 0);
    CHECK(spurious == 0);
    CHECK(wall_missed == 0);
    CHECK(wall_spurious == 0);
    // The test is only meaningful if contacts form and the list is reused between rebuilds.
    CHECK(contact_steps > 5000);
    CHECK(wall_steps > 500);
    CHECK(sim.rebuild_count() > 5);
    CHECK(sim.rebuild_count() < steps / 2);
  }
}

TEST_CASE("Verlet criterion: head-on approach across a gap just wider than the skin", "[neighbor]") {
  // Two balls (and a ball and a wall) start 1.01 skin apart, outside each other's list, and close in at
  // the same speed. Each covers only half the gap before they touch, so the list must be rebuilt once a
  // ball has moved more than skin/2; a criterion any looser misses the contact.
  const double r = 1.0e-3, skin = 0.1 * r, dt = 1.0e-5, v = skin / 40.0 / dt;
  for (std::uint32_t reorder : {0u, 1u}) {
    INFO("reorder_interval " << reorder);
    ParticleStore store;
    store.add({0.0, 0.0, 0.0}, r, kDensity);
    store.add({2.0 * r + 1.01 * skin, 0.0, 0.0}, r, kDensity);
    store.add({0.0, 10.0 * r, 0.0}, r, kDensity);  // approaches the wall y = 10 r + r + 1.01 skin
    store.vx[0] = v;
    store.vx[1] = -v;
    store.vy[2] = v;
    MaterialTable mat;
    MaterialPair m;
    m.kn = 1.0e3;
    m.ks = 1.0e2;
    mat.ball_ball = {m};
    mat.ball_wall = {m};
    SimulationSettings set;
    set.timestep = dt;
    set.local_damping = 0.0;
    set.skin = skin;
    set.reorder_interval = reorder;
    Simulation sim(std::move(store), mat, set);
    sim.add_plane({0.0, 11.0 * r + 1.01 * skin, 0.0}, {0.0, -1.0, 0.0}, {0.0, -v, 0.0});
    std::size_t missed = 0, wall_missed = 0, touching_steps = 0, wall_touching_steps = 0;
    for (int s = 0; s < 60; ++s) {
      const Snapshot before = snapshot(sim);
      sim.step();
      const ParticleStore& p = sim.particles();
      const std::vector<Pair> ref = overlapping_pairs(before);
      std::size_t active = 0;
      for (std::uint32_t c = 0; c < sim.ball_contacts().size(); ++c) active += pair_active(sim.ball_contacts(), c);
      touching_steps += ref.size();
      missed += ref.size() - std::min(ref.size(), active);
      const std::vector<Pair> wref = overlapping_wall_pairs(before);
      std::size_t wactive = 0;
      for (std::uint32_t c = 0; c < sim.wall_contacts().size(); ++c) {
        wactive += wall_active(sim.wall_contacts(), c) && p.id[sim.wall_contacts().ball[c]] == 2;
      }
      wall_touching_steps += wref.size();
      wall_missed += wref.size() - std::min(wref.size(), wactive);
    }
    CHECK(touching_steps > 0);
    CHECK(wall_touching_steps > 0);
    CHECK(missed == 0);
    CHECK(wall_missed == 0);
  }
}

namespace {

/// A loaded frictional packing: overlapping jittered lattice compressed by moving walls.
Simulation make_packing(unsigned seed, double skin_factor) {
  const double r0 = 1.0e-3;
  const std::uint32_t m = 8;
  const double a = 2.0 * r0;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<std::pair<Vec3, double>> balls;
  for (std::uint32_t i = 0; i < m; ++i)
    for (std::uint32_t j = 0; j < m; ++j)
      for (std::uint32_t k = 0; k < m; ++k)
        balls.push_back({{(i + 0.5) * a + 0.02 * r0 * u(rng), (j + 0.5) * a + 0.02 * r0 * u(rng),
                          (k + 0.5) * a + 0.02 * r0 * u(rng)},
                         r0 * (1.0 + 0.02 * u(rng))});
  std::shuffle(balls.begin(), balls.end(), rng);
  ParticleStore store;
  for (const auto& b : balls) store.add(b.first, b.second, kDensity);
  for (std::uint32_t k = 0; k < store.size(); ++k) {
    store.vx[k] = 0.05 * u(rng);
    store.wz[k] = 20.0 * u(rng);
  }
  MaterialTable mat;
  MaterialPair bb;
  bb.kn = 1.0e3;
  bb.ks = 4.0e2;
  bb.friction = 0.5;
  bb.rolling_friction = 0.3;
  MaterialPair bw = bb;
  bw.rolling_friction = 0.0;
  mat.ball_ball = {bb};
  mat.ball_wall = {bw};
  SimulationSettings set;
  set.timestep = 5.0e-6;
  set.local_damping = 0.0;
  set.skin = skin_factor * r0;
  set.reorder_interval = 1;
  Simulation sim(std::move(store), mat, set);
  const double L = m * a;
  const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const Vec3& e : axes) {
    sim.add_plane(Vec3{}, e, 0.5 * e);
    sim.add_plane(L * e, -1.0 * e, -0.5 * e);
  }
  return sim;
}

using Key = std::pair<std::uint32_t, std::uint32_t>;

std::map<Key, ContactHistory> pair_history_by_id(const Simulation& sim) {
  std::map<Key, ContactHistory> out;
  const ParticleStore& p = sim.particles();
  const BallBallContacts& c = sim.ball_contacts();
  for (std::uint32_t k = 0; k < c.size(); ++k) out[{p.id[c.owner[k]], p.id[c.partner[k]]}] = pair_history(c, k);
  return out;
}

std::map<Key, ContactHistory> wall_history_by_id(const Simulation& sim) {
  std::map<Key, ContactHistory> out;
  const ParticleStore& p = sim.particles();
  const BallWallContacts& c = sim.wall_contacts();
  for (std::uint32_t k = 0; k < c.size(); ++k) out[{p.id[c.ball[k]], c.wall[k]}] = wall_history(c, k);
  return out;
}

bool same(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }
bool same(const ContactHistory& a, const ContactHistory& b) {
  return same(a.shear_force, b.shear_force) && same(a.rolling_moment, b.rolling_moment);
}
bool is_zero(const ContactHistory& h) { return same(h, ContactHistory{}); }

/// Bitwise comparison of two keyed history maps; a contact missing on one side must have zero history.
std::size_t history_differences(const std::map<Key, ContactHistory>& a, const std::map<Key, ContactHistory>& b) {
  std::size_t bad = 0;
  for (const auto& [k, h] : a) {
    auto it = b.find(k);
    if (it == b.end() ? !is_zero(h) : !same(h, it->second)) ++bad;
  }
  for (const auto& [k, h] : b)
    if (!a.count(k) && !is_zero(h)) ++bad;
  return bad;
}

void check_ids_consistent(const ParticleStore& p, const std::vector<double>& radius_by_id) {
  const std::uint32_t n = p.size();
  REQUIRE(p.index_of_id.size() == n);
  std::size_t bad = 0;
  std::vector<char> seen(n, 0);
  for (std::uint32_t i = 0; i < n; ++i) {
    if (p.id[i] >= n || seen[p.id[i]]) { ++bad; continue; }
    seen[p.id[i]] = 1;
    if (p.index_of_id[p.id[i]] != i) ++bad;
    if (p.radius[i] != radius_by_id[p.id[i]]) ++bad;  // the id still names the same ball
  }
  CHECK(bad == 0);
}

}  // namespace

TEST_CASE("contact history survives a forced rebuild with reordering and ids stay stable", "[neighbor]") {
  for (double skin_factor : {0.1, 0.3, 1.0}) {
    INFO("skin " << skin_factor << " R");
    Simulation a = make_packing(7, skin_factor);
    std::vector<double> radius_by_id(a.particles().size());
    for (std::uint32_t i = 0; i < a.particles().size(); ++i) radius_by_id[a.particles().id[i]] = a.particles().radius[i];
    a.run(300);

    // At each step, b = a copy of a whose list is rebuilt (and, reorder_interval = 1, permuted into cell
    // order) by force. Steps where a rebuilds by itself, or where the permutation is the identity (no ball
    // changed cell since a's last rebuild), teach nothing and are skipped.
    int tested = 0, skipped_identity = 0;
    for (int attempt = 0; attempt < 600 && tested < 3; ++attempt) {
      Simulation b = a;
      REQUIRE(b.state_hash() == a.state_hash());
      const std::vector<std::uint32_t> order_before = b.particles().id;
      std::size_t loaded = 0;
      for (const auto& kv : pair_history_by_id(b))
        if (norm2(kv.second.shear_force) > 0.0) ++loaded;
      const std::uint64_t rebuilds = a.rebuild_count();
      a.step();
      if (a.rebuild_count() != rebuilds) continue;
      b.invalidate_neighbors();
      b.step();
      REQUIRE(b.rebuild_count() == rebuilds + 1);
      if (b.particles().id == order_before) {
        ++skipped_identity;
        continue;
      }
      ++tested;
      INFO("forced rebuild at step " << b.step_count());
      CHECK(loaded > 50);  // there was shear history to carry

      // The contact update of this step only reads the pair's own state and the carried history, so the
      // history after it must be bitwise the same whether or not the list was rebuilt and reordered.
      CHECK(history_differences(pair_history_by_id(a), pair_history_by_id(b)) == 0);
      CHECK(history_differences(wall_history_by_id(a), wall_history_by_id(b)) == 0);
      check_ids_consistent(b.particles(), radius_by_id);

      // Same balls at the same places (the gather order differs, so to rounding only).
      const ParticleStore& pa = a.particles();
      const ParticleStore& pb = b.particles();
      double worst = 0.0;
      for (std::uint32_t id = 0; id < pa.size(); ++id) {
        const std::uint32_t ia = pa.index_of_id[id], ib = pb.index_of_id[id];
        worst = std::max({worst, std::fabs(pa.x[ia] - pb.x[ib]), std::fabs(pa.y[ia] - pb.y[ib]), std::fabs(pa.z[ia] - pb.z[ib])});
      }
      CHECK(worst <= 1e-15);

      // And the reordered copy goes on like the original.
      b.run(20);
      check_ids_consistent(b.particles(), radius_by_id);
    }
    INFO("steps skipped because the permutation was the identity: " << skipped_identity);
    REQUIRE(tested > 0);
  }
}

TEST_CASE("carry_history merges keyed rows: surviving and new and removed contacts", "[neighbor]") {
  auto h = [](double v) {
    ContactHistory c;
    c.shear_force = {v, -v, 0.5 * v};
    c.rolling_moment = {0.0, v * 1e-3, -v};
    return c;
  };
  // Old rows (keys ascending per row):  row0 {1, 3, 5}  row1 {}  row2 {2, 7}  row3 {0, 9}  row4 {4}
  const std::vector<std::uint32_t> old_begin = {0, 3, 3, 5, 7, 8};
  const std::vector<std::uint32_t> old_key = {1, 3, 5, 2, 7, 0, 9, 4};
  std::vector<ContactHistory> old_hist;
  for (std::uint32_t k = 0; k < old_key.size(); ++k) old_hist.push_back(h(10.0 * (k + 1)));

  SECTION("same row order") {
    // New rows: row0 {0, 3, 4, 5, 6} (3, 5 survive; 0, 4, 6 new; 1 removed)
    //           row1 {8}             (new in an empty row)
    //           row2 {}              (2 and 7 removed)
    //           row3 {9}             (9 survives, 0 removed)
    //           row4 {1, 4, 11}      (4 survives between new ones)
    const std::vector<std::uint32_t> nb = {0, 5, 6, 6, 7, 10};
    const std::vector<std::uint32_t> nk = {0, 3, 4, 5, 6, 8, 9, 1, 4, 11};
    std::vector<ContactHistory> out(nk.size(), h(-99.0));  // garbage that must be overwritten
    run_carry_history(5, nb, nk, nullptr, old_begin, old_key, old_hist, out);
    const std::vector<ContactHistory> expect = {ContactHistory{}, h(20), ContactHistory{}, h(30), ContactHistory{},
                                                ContactHistory{}, h(70), ContactHistory{}, h(80), ContactHistory{}};
    for (std::size_t k = 0; k < nk.size(); ++k) {
      INFO("new contact " << k << " key " << nk[k]);
      CHECK(same(out[k], expect[k]));
    }
  }
  SECTION("permuted rows (reordering): new row r is old row old_row_of[r]") {
    // new row0 = old row3, new row1 = old row0, new row2 = old row4, new row3 = old row2, new row4 = old row1
    const std::vector<std::uint32_t> old_row_of = {3, 0, 4, 2, 1};
    // new row0 {0, 9}   both survive         new row1 {1, 5, 6}  1, 5 survive, 6 new (3 removed)
    // new row2 {}       4 removed            new row3 {7}        7 survives (2 removed)
    // new row4 {3}      new (old row1 empty; key 3 lives in another row and must not be picked up)
    const std::vector<std::uint32_t> nb = {0, 2, 5, 5, 6, 7};
    const std::vector<std::uint32_t> nk = {0, 9, 1, 5, 6, 7, 3};
    std::vector<ContactHistory> out(nk.size(), h(-99.0));
    run_carry_history(5, nb, nk, old_row_of.data(), old_begin, old_key, old_hist, out);
    const std::vector<ContactHistory> expect = {h(60), h(70), h(10), h(30), ContactHistory{}, h(50), ContactHistory{}};
    for (std::size_t k = 0; k < nk.size(); ++k) {
      INFO("new contact " << k << " key " << nk[k]);
      CHECK(same(out[k], expect[k]));
    }
  }
  SECTION("large rows across many parallel blocks") {
    const std::uint32_t rows = 5000;
    std::vector<std::uint32_t> ob{0}, ok, nb{0}, nk;
    std::vector<ContactHistory> oh;
    std::mt19937 rng(5);
    std::vector<ContactHistory> expect;
    for (std::uint32_t r = 0; r < rows; ++r) {
      std::vector<std::uint32_t> keys;
      for (std::uint32_t k = 0; k < 20; ++k)
        if (rng() % 2) keys.push_back(k);
      for (std::uint32_t k : keys) {
        ok.push_back(k);
        oh.push_back(h(r * 100.0 + k + 1));
      }
      ob.push_back(static_cast<std::uint32_t>(ok.size()));
      for (std::uint32_t k = 0; k < 20; ++k)
        if (rng() % 2) {
          nk.push_back(k);
          const bool survives = std::find(keys.begin(), keys.end(), k) != keys.end();
          expect.push_back(survives ? h(r * 100.0 + k + 1) : ContactHistory{});
        }
      nb.push_back(static_cast<std::uint32_t>(nk.size()));
    }
    std::vector<ContactHistory> out(nk.size(), h(-1.0));
    run_carry_history(rows, nb, nk, nullptr, ob, ok, oh, out);
    std::size_t bad = 0;
    for (std::size_t k = 0; k < out.size(); ++k)
      if (!same(out[k], expect[k])) ++bad;
    CHECK(bad == 0);
  }
}
