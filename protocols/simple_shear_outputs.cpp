#include "protocols/simple_shear_outputs.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "protocols/record_fields.hpp"
#include "protocols/results_file.hpp"
#include "runtime/analysis/fabric.hpp"
#include "runtime/analysis/force_chains.hpp"
#include "runtime/analysis/zones.hpp"
#include "runtime/output/csv.hpp"
#include "runtime/output/flat_arrays.hpp"
#include "runtime/output/hdf5.hpp"
#include "runtime/output/plot.hpp"
#include "runtime/output/xdmf.hpp"
#include "runtime/particle_store.hpp"

namespace grainlab {

namespace {

std::vector<double> field(const std::vector<ShearRecord>& records, double ShearRecord::*m, double scale = 1.0) {
  std::vector<double> v;
  for (const ShearRecord& r : records) v.push_back(scale * (r.*m));
  return v;
}

/// Linear interpolation of y at x in a curve with ascending x; NaN outside.
double interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  for (std::size_t i = 1; i < x.size(); ++i)
    if (x[i - 1] <= at && at <= x[i]) {
      if (x[i] == x[i - 1]) return y[i];
      if (std::isnan(y[i - 1])) return y[i];
      return y[i - 1] + (y[i] - y[i - 1]) * (at - x[i - 1]) / (x[i] - x[i - 1]);
    }
  return NAN;
}

std::string percent_tag(double gamma) {
  char b[16];
  std::snprintf(b, sizeof b, "%03d", static_cast<int>(std::lround(100.0 * gamma)));
  return b;
}

/// Force chains of one snapshot: the strong network (F_n > ⟨F_n⟩) in a slab four mean branch lengths thick
/// (through the axis for the front x–z view, at mid-height for the top x–y view), so that single chains stay
/// visible instead of the whole depth's contacts overlapping. Line width and colour grow with F_n/⟨F_n⟩ (colour
/// bar 1 … 6; stronger chains are drawn on top).
void force_chain_png(const std::string& path, const ShearSnapshot& s, bool front, double radius, double height) {
  const ForceChains fc = force_chains(s.grains, s.contacts, ChainSelection::above_mean);
  double branch = 0.0;
  for (const ForceChainSegment& g : fc.segments) branch += norm(g.x2 - g.x1);
  branch = fc.segments.empty() ? 0.0 : branch / static_cast<double>(fc.segments.size());
  const double half_slab = 2.0 * branch;
  constexpr double ratio_top = 6.0;  // F_n/<F_n> at the top of the colour scale
  plot::SegmentPlot p;
  char t[128];
  if (front)
    std::snprintf(t, sizeof t, "Force chains, x-z slab |y| < %.1f mm, γ = %.0f %%", 1e3 * half_slab, 100.0 * s.gamma);
  else
    std::snprintf(t, sizeof t, "Force chains, x-y slab |z - H/2| < %.1f mm, γ = %.0f %%", 1e3 * half_slab, 100.0 * s.gamma);
  p.title(t).x_label("x", "mm").y_label(front ? "z" : "y", "mm");
  p.colour_bar("F_{n} / ⟨F_{n}⟩", 1.0, ratio_top);
  if (front) p.size(1100, 560);
  else p.size(900, 800);
  const double R = 1e3 * radius;
  if (front) p.bounds(-1.4 * R, 1.6 * R, -0.05 * 1e3 * height, 1.05 * 1e3 * height);
  else p.bounds(-1.3 * R, 1.5 * R, -1.3 * R, 1.3 * R);
  const double mean = fc.mean_normal_force > 0.0 ? fc.mean_normal_force : 1.0;
  for (const ForceChainSegment& g : fc.segments) {
    const Vec3 mid = 0.5 * (g.x1 + g.x2);
    if (front ? std::abs(mid.y) > half_slab : std::abs(mid.z - 0.5 * height) > half_slab) continue;
    const double ratio = g.normal_force / mean;
    const double w = std::min(7.0, 0.6 + 0.8 * ratio);
    const plot::Rgb c = plot::colour_map(std::clamp((ratio - 1.0) / (ratio_top - 1.0), 0.0, 1.0));
    const double a0 = 1e3 * g.x1.x, a1 = 1e3 * g.x2.x;
    const double b0 = 1e3 * (front ? g.x1.z : g.x1.y), b1 = 1e3 * (front ? g.x2.z : g.x2.y);
    p.add(a0, b0, a1, b1, w, c);
  }
  if (p.segment_count() == 0) p.add(0, 0, 0, 0, 1.0, plot::white);
  p.save(path);
}

}  // namespace

ShearSummary summarize_simple_shear(const std::vector<ShearRecord>& records, double vertical_stress,
                                    VerticalControl control) {
  ShearSummary s;
  if (records.empty()) return s;
  const ShearRecord &first = records.front(), &last = records.back();
  s.e0 = first.void_ratio;
  s.final_void_ratio = last.void_ratio;
  s.e0_interior = first.void_ratio_interior;
  s.final_void_ratio_interior = last.void_ratio_interior;
  s.e0_sphere = first.void_ratio_sphere;
  s.final_void_ratio_sphere = last.void_ratio_sphere;
  s.sigma_v0 = first.sigma_v;
  s.final_sigma_v = last.sigma_v;
  s.min_sigma_v = s.max_sigma_v = first.sigma_v;
  for (const ShearRecord& r : records) {
    s.min_sigma_v = std::min(s.min_sigma_v, r.sigma_v);
    s.max_sigma_v = std::max(s.max_sigma_v, r.sigma_v);
    s.max_sigma_v_drop = std::max(s.max_sigma_v_drop, r.sigma_v_change);
  }
  s.Z0 = records.front().Z;
  s.Z_final = records.back().Z;
  std::vector<double> g, tau, nc, ts;
  double sum_i = 0.0;
  std::size_t n_i = 0;
  for (std::size_t k = 0; k < records.size(); ++k) {
    const ShearRecord& r = records[k];
    g.push_back(r.gamma), tau.push_back(r.tau), nc.push_back(r.non_coaxiality), ts.push_back(r.theta_sigma_sphere);
    if (k > 0) {
      if (r.stress_ratio > s.peak_stress_ratio) s.peak_stress_ratio = r.stress_ratio, s.peak_gamma = r.gamma;
      s.max_sigma_v_error = std::max(s.max_sigma_v_error, std::abs(r.sigma_v - vertical_stress) / vertical_stress);
      sum_i += r.inertial_number, ++n_i;
      s.max_inertial_number = std::max(s.max_inertial_number, r.inertial_number);
    }
  }
  s.mean_inertial_number = n_i ? sum_i / static_cast<double>(n_i) : 0.0;
  if (control == VerticalControl::height) s.max_sigma_v_error = NAN;
  for (int k = 0; k < 5; ++k) {
    s.tau_at[k] = interpolate(g, tau, kShearSummaryStrains[k]);
    s.non_coaxiality_at[k] = interpolate(g, nc, kShearSummaryStrains[k]);
    s.theta_sigma_at[k] = interpolate(g, ts, kShearSummaryStrains[k]);
  }
  return s;
}

std::vector<ColumnLine> default_column_lines(double radius) {
  return {{-radius / 2, 0.0}, {-radius / 6, 0.0}, {radius / 6, 0.0}, {radius / 2, 0.0}};
}

ParticleColumns shear_columns(const SimpleShearTest& test, double d50) {
  const double r = test.spec().column_radius > 0.0 ? test.spec().column_radius : d50;
  return tag_columns(test.initial_state(), default_column_lines(test.radius()), r);
}

std::vector<ColumnShape> column_shapes(const SimpleShearTest& test, const ParticleColumns& columns,
                                       const ShearSnapshot& snapshot, double d50) {
  std::vector<ColumnShape> out;
  for (std::uint32_t k = 0; k < columns.lines.size(); ++k)
    out.push_back(column_displacement_shape(test.initial_state(), snapshot.grains, columns, k, 2.0 * d50));
  return out;
}

void write_shear_frame(const std::string& dir, const Simulation& sim, const ShearSnapshot& snap, int index,
                       std::vector<vtk::PvdEntry>& entries) {
  std::filesystem::create_directories(dir + "/vtk");
  char stem[32];
  std::snprintf(stem, sizeof stem, "%04d_gamma%s", index, percent_tag(snap.gamma).c_str());
  const std::string p = std::string("vtk/particles_") + stem + ".vtp", c = std::string("vtk/contacts_") + stem + ".vtp",
                    w = std::string("vtk/rings_") + stem + ".vtp";
  vtk::write_particles_vtp(dir + "/" + p, sim.particles());
  vtk::write_contacts_vtp(dir + "/" + c, vtk::ball_contact_segments(snap.grains, snap.contacts));
  vtk::write_walls_vtp(dir + "/" + w, sim.mesh_walls());
  entries.push_back({snap.time, p, 0});
  entries.push_back({snap.time, c, 1});
  entries.push_back({snap.time, w, 2});
  vtk::write_pvd(dir + "/shear.pvd", entries);
}

namespace {

/// The record whose γ is nearest `gamma` (the first of equals).
const ShearRecord& nearest_record(const std::vector<ShearRecord>& records, double gamma) {
  const ShearRecord* rec = &records.front();
  for (const ShearRecord& r : records)
    if (std::abs(r.gamma - gamma) < std::abs(rec->gamma - gamma)) rec = &r;
  return *rec;
}

void write_summary_attributes(hdf5::Group& s, const ShearSummary& summary, VerticalControl control) {
  s.set_attribute("e0", summary.e0);
  s.set_attribute("final_void_ratio", summary.final_void_ratio);
  s.set_attribute("e0_interior", summary.e0_interior);
  s.set_attribute("final_void_ratio_interior", summary.final_void_ratio_interior);
  s.set_attribute("e0_sphere", summary.e0_sphere);
  s.set_attribute("final_void_ratio_sphere", summary.final_void_ratio_sphere);
  s.set_attribute("vertical_control", vertical_control_name(control));
  s.set_attribute("sigma_v0_Pa", summary.sigma_v0);
  s.set_attribute("final_sigma_v_Pa", summary.final_sigma_v);
  s.set_attribute("max_sigma_v_drop_Pa", summary.max_sigma_v_drop);
  s.set_attribute("peak_stress_ratio", summary.peak_stress_ratio);
  s.set_attribute("peak_gamma", summary.peak_gamma);
  s.set_attribute("gamma_at", std::vector<double>(std::begin(kShearSummaryStrains), std::end(kShearSummaryStrains)));
  s.set_attribute("tau_at_Pa", std::vector<double>(std::begin(summary.tau_at), std::end(summary.tau_at)));
  s.set_attribute("non_coaxiality_at_deg",
                  std::vector<double>(std::begin(summary.non_coaxiality_at), std::end(summary.non_coaxiality_at)));
  s.set_attribute("Z0", summary.Z0);
  s.set_attribute("Z_final", summary.Z_final);
  s.set_attribute("mean_inertial_number", summary.mean_inertial_number);
}

/// One full record's group: grains, contacts, zone void ratios, fabric, rose and the particle columns.
void write_snapshot_group(hdf5::Group& g, const ShearSnapshot& snap, const std::vector<ShearRecord>& records,
                          const SimpleShearTest& test, const ParticleColumns& columns, double d50) {
  g.set_attribute("gamma", snap.gamma);
  g.set_attribute("time", snap.time);
  g.write("position", flatten(snap.grains.position), snap.grains.size(), 3).set_attribute("unit", "m (grain id order)");
  g.write("radius", snap.grains.radius).set_attribute("unit", "m");
  {
    hdf5::Group contacts = g.group("contacts");
    write_contact_set(contacts, snap.contacts);
  }
  // zones at the snapshot (bottom to top): the cell height is the top of the grains' slab in the record
  const ShearRecord& rec = nearest_record(records, snap.gamma);
  const ZoneProfile zp = zone_void_ratios(snap.grains, 0.0, rec.height, 6, test.radius());
  std::vector<double> ze, zn;
  for (const ZoneVoidRatio& z : zp.zones) ze.push_back(z.void_ratio), zn.push_back(z.normalised_void_ratio);
  g.write("zone_void_ratio", ze).set_attribute("unit", "- (bottom zone first)");
  g.write("zone_void_ratio_normalised", zn).set_attribute("unit", "- (e_zone / e_tot)");
  g.set_attribute("e_tot", zp.void_ratio);
  const Fabric fab = fabric_tensor(snap.contacts);
  g.write("fabric", std::vector<double>(fab.tensor.m.begin(), fab.tensor.m.end()), 3, 3).set_attribute("unit", "-");
  const RoseHistogram rose = rose_histogram(snap.contacts, RosePlane::xz, 36);
  std::vector<std::int64_t> counts(rose.counts.begin(), rose.counts.end());
  g.write("rose_xz", counts).set_attribute("unit", "contacts per 5 deg bin from +x towards +z, [0, 180)");
  const std::vector<ColumnShape> shapes = column_shapes(test, columns, snap, d50);
  for (std::uint32_t k = 0; k < columns.lines.size(); ++k) {
    hdf5::Group cg = g.group("columns/" + std::to_string(k));
    cg.set_attribute("line_x", columns.lines[k].x);
    cg.write("position", flatten(column_positions(snap.grains, columns, k)), columns.grains[k].size(), 3)
        .set_attribute("unit", "m");
    const ColumnShape& sh = shapes[k];
    cg.set_attribute("shear_angle_deg", sh.shear_angle * 180.0 / kPi);
    cg.set_attribute("max_deviation_m", sh.max_deviation);
    cg.set_attribute("rms_deviation_m", sh.rms_deviation);
    cg.set_attribute("max_local_shear", sh.max_local_shear);
  }
}

/// The test's groups of results.h5 (`/summary`, `/records/gamma_*`) and results.xmf over them.
void write_results_groups(hdf5::File& f, const std::string& dir, const SimpleShearTest& test,
                          const std::vector<ShearRecord>& records, const std::vector<ShearSnapshot>& snapshots,
                          const ShearSummary& summary, const ParticleColumns& columns, double d50,
                          std::vector<std::string>& files) {
  {
    hdf5::Group s = f.group("summary");
    write_summary_attributes(s, summary, test.spec().vertical_control);
    for (const ShearSnapshot& snap : snapshots) {
      hdf5::Group g = f.group("records/gamma_" + percent_tag(snap.gamma));
      write_snapshot_group(g, snap, records, test, columns, d50);
    }
  }
  files.push_back("results.h5");
  std::vector<xdmf::Frame> frames;  // the full records' grains, for ParaView's XDMF reader
  for (const ShearSnapshot& snap : snapshots)
    frames.push_back({snap.time, "/records/gamma_" + percent_tag(snap.gamma), snap.grains.size(), {{"radius", "radius", 1}}});
  xdmf::write_particles_xdmf(dir + "/results.xmf", "results.h5", frames);
  files.push_back("results.xmf");
}

/// The curves against γ: stresses, stress path, void ratios, coordination numbers, principal angles.
void plot_curves(const std::string& dir, const SimpleShearTest& test, const std::vector<ShearRecord>& records,
                 std::vector<std::string>& files) {
  const std::vector<double> g = field(records, &ShearRecord::gamma, 100.0);
  auto one = [&](const std::string& file, const std::string& title, const std::string& ylabel,
                 const std::string& unit, const std::vector<std::pair<std::string, std::vector<double>>>& lines) {
    plot::LinePlot p;
    p.title(title).x_label("shear strain γ", "%").y_label(ylabel, unit).grid();
    for (const auto& [name, y] : lines) p.add_line(name, g, y);
    p.save(dir + "/" + file);
    files.push_back(file);
  };
  one("tau_gamma.png", "Shear stress", "τ", "kPa",
      {{"bottom plate", field(records, &ShearRecord::tau, 1e-3)}, {"top cap", field(records, &ShearRecord::tau_cap, 1e-3)}});
  one("sigma_v_gamma.png", "Vertical stress", "σ_{v}", "kPa",
      {{"top cap", field(records, &ShearRecord::sigma_v, 1e-3)},
       {"bottom plate", field(records, &ShearRecord::sigma_v_bottom, 1e-3)}});
  if (test.spec().vertical_control == VerticalControl::height)
    one("sigma_v_change_gamma.png", "Vertical stress change (constant height)", "σ_{v0} − σ_{v}", "kPa",
        {{"equivalent pore pressure Δu", field(records, &ShearRecord::sigma_v_change, 1e-3)}});
  {  // stress path τ against σ_v (cap)
    plot::LinePlot p;
    p.title("Stress path").x_label("σ_{v}", "kPa").y_label("τ", "kPa").grid();
    p.add_line("bottom plate τ", field(records, &ShearRecord::sigma_v, 1e-3), field(records, &ShearRecord::tau, 1e-3));
    p.save(dir + "/stress_path.png");
    files.push_back("stress_path.png");
  }
  one("void_ratio_gamma.png", "Void ratio", "e", "-",
      {{"e_tot (whole cell)", field(records, &ShearRecord::void_ratio)},
       {"zones 2-5 (interior)", field(records, &ShearRecord::void_ratio_interior)},
       {"measurement sphere", field(records, &ShearRecord::void_ratio_sphere)}});
  one("coordination_gamma.png", "Coordination numbers", "coordination", "-",
      {{"Z = 2C/N", field(records, &ShearRecord::Z)}, {"Z_w (walls)", field(records, &ShearRecord::Z_walls)},
       {"Z_m (mechanical)", field(records, &ShearRecord::Z_mechanical)},
       {"C/N", field(records, &ShearRecord::contacts_per_grain)}});
  one("non_coaxiality_gamma.png", "Principal angles, x-z (from z to x)", "angle", "°",
      {{"σ, sphere", field(records, &ShearRecord::theta_sigma_sphere)},
       {"σ, specimen", field(records, &ShearRecord::theta_sigma_specimen)},
       {"Δε, increment", field(records, &ShearRecord::theta_strain_increment)},
       {"σ - Δε (non-coaxiality)", field(records, &ShearRecord::non_coaxiality)},
       {"σ - ε rate (velocity fit)", field(records, &ShearRecord::non_coaxiality_velocity)}});
}

/// Zone void ratios e_zone/e_tot: against zone mid-height, one line per full record (as in the study), and
/// along the test.
void plot_zone_void_ratios(const std::string& dir, const std::vector<ShearRecord>& records,
                           const std::vector<ShearSnapshot>& snapshots, std::vector<std::string>& files) {
  plot::LinePlot p;
  p.title("Zone void ratio / e_{tot}").x_label("e_{zone} / e_{tot}", "-").y_label("zone", "1 = bottom").grid();
  for (const ShearSnapshot& snap : snapshots) {
    const ShearRecord& rec = nearest_record(records, snap.gamma);
    std::vector<double> x(rec.zone_e, rec.zone_e + 6), y{1, 2, 3, 4, 5, 6};
    char name[32];
    std::snprintf(name, sizeof name, "γ = %.0f %%", 100.0 * snap.gamma);
    plot::Series s;
    s.name = name, s.x = x, s.y = y, s.markers = true;
    p.add(s);
  }
  p.save(dir + "/zone_void_ratios.png");
  files.push_back("zone_void_ratios.png");
  const std::vector<double> g = field(records, &ShearRecord::gamma, 100.0);
  plot::LinePlot q;
  q.title("Zone e / e_{tot} along the test").x_label("shear strain γ", "%").y_label("e_{zone} / e_{tot}", "-").grid();
  for (int k = 0; k < 6; ++k) {
    std::vector<double> y;
    for (const ShearRecord& r : records) y.push_back(r.zone_e[k]);
    q.add_line("zone " + std::to_string(k + 1), g, y);
  }
  q.save(dir + "/zone_void_ratios_gamma.png");
  files.push_back("zone_void_ratios_gamma.png");
}

/// The particle columns: x against z of each column at each full record.
void plot_columns(const std::string& dir, const ParticleColumns& columns, const std::vector<ShearSnapshot>& snapshots,
                  std::vector<std::string>& files) {
  plot::FigureGrid grid(1, static_cast<int>(columns.lines.size()), 420, 560);
  for (std::uint32_t k = 0; k < columns.lines.size(); ++k) {
    plot::LinePlot& p = grid.panel(0, static_cast<int>(k));
    char t[48];
    std::snprintf(t, sizeof t, "column x0 = %.1f mm", 1e3 * columns.lines[k].x);
    p.title(t).x_label("x", "mm").y_label("z", "mm");
    for (const ShearSnapshot& snap : snapshots) {
      std::vector<double> x, z;
      for (const Vec3& v : column_positions(snap.grains, columns, k)) x.push_back(1e3 * v.x), z.push_back(1e3 * v.z);
      char name[32];
      std::snprintf(name, sizeof name, "γ %.0f %%", 100.0 * snap.gamma);
      plot::Series s;
      s.name = name, s.x = x, s.y = z, s.line = false, s.markers = true, s.marker_size = 4.0;
      p.add(s);
    }
  }
  grid.save(dir + "/columns.png");
  files.push_back("columns.png");
}

/// Contact-normal rose (x–z) of the first and last full record.
void plot_rose(const std::string& dir, const std::vector<ShearSnapshot>& snapshots, std::vector<std::string>& files) {
  plot::LinePlot p;
  p.title("Contact normals in the x-z plane").x_label("angle from +x towards +z", "°").y_label("fraction per bin", "-").grid();
  for (const ShearSnapshot* snap : {&snapshots.front(), &snapshots.back()}) {
    const RoseHistogram rose = rose_histogram(snap->contacts, RosePlane::xz, 36);
    double total = 0.0;
    for (auto c : rose.counts) total += static_cast<double>(c);
    std::vector<double> a, v;
    for (std::size_t k = 0; k < rose.counts.size(); ++k)
      a.push_back((k + 0.5) * rose.bin_width * 180.0 / kPi), v.push_back(total > 0 ? rose.counts[k] / total : 0.0);
    char name[32];
    std::snprintf(name, sizeof name, "γ = %.0f %%", 100.0 * snap->gamma);
    p.add_line(name, a, v);
  }
  p.save(dir + "/rose_xz.png");
  files.push_back("rose_xz.png");
}

/// Force chains (front and top views) at the full records nearest the γ values asked for (within 1 %).
void plot_force_chains(const std::string& dir, const SimpleShearTest& test, const std::vector<ShearRecord>& records,
                       const std::vector<ShearSnapshot>& snapshots, const std::vector<double>& wanted,
                       std::vector<std::string>& files) {
  for (double want : wanted) {
    const ShearSnapshot* best = nullptr;
    for (const ShearSnapshot& s : snapshots)
      if (!best || std::abs(s.gamma - want) < std::abs(best->gamma - want)) best = &s;
    if (!best || std::abs(best->gamma - want) > 0.01) continue;  // not reached
    const ShearRecord& rec = nearest_record(records, best->gamma);
    const std::string tag = percent_tag(want);
    force_chain_png(dir + "/force_chains_front_" + tag + ".png", *best, true, test.radius(), rec.height);
    force_chain_png(dir + "/force_chains_top_" + tag + ".png", *best, false, test.radius(), rec.height);
    files.push_back("force_chains_front_" + tag + ".png");
    files.push_back("force_chains_top_" + tag + ".png");
  }
}

void write_curves_csv(const std::string& dir, const std::vector<ShearRecord>& records, std::vector<std::string>& files) {
  std::vector<std::vector<double>> rows;
  for (const ShearRecord& r : records)
    rows.push_back({r.gamma, r.tau, r.sigma_v, r.void_ratio, r.Z, r.theta_sigma_sphere, r.theta_strain_increment,
                    r.non_coaxiality});
  write_csv(dir + "/curves.csv",
            {{"gamma", "-"}, {"tau", "Pa"}, {"sigma_v", "Pa"}, {"void_ratio", "-"}, {"Z", "-"},
             {"theta_sigma", "deg"}, {"theta_strain_increment", "deg"}, {"non_coaxiality", "deg"}},
            rows);
  files.push_back("curves.csv");
}

}  // namespace

std::vector<std::string> write_simple_shear_outputs(const std::string& dir, const SimpleShearTest& test,
                                                    const std::vector<ShearRecord>& records,
                                                    const std::vector<ShearSnapshot>& snapshots,
                                                    const ShearSummary& summary, double d50,
                                                    const ShearOutputOptions& options, hdf5::File* results) {
  std::vector<std::string> files;
  const ParticleColumns columns = shear_columns(test, d50);
  if (results) write_results_groups(*results, dir, test, records, snapshots, summary, columns, d50, files);
  if (options.plots) {
    plot_curves(dir, test, records, files);
    plot_zone_void_ratios(dir, records, snapshots, files);
    plot_columns(dir, columns, snapshots, files);
    if (!snapshots.empty()) plot_rose(dir, snapshots, files);
    plot_force_chains(dir, test, records, snapshots, options.force_chain_records, files);
    write_curves_csv(dir, records, files);
  }
  return files;
}

}  // namespace grainlab
