#include "rft/run.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/text.hpp"
#include "core/units.hpp"
#include "geometry/body.hpp"
#include "geometry/pose.hpp"
#include "io/atomic_file.hpp"
#include "io/config.hpp"
#include "io/config_sections.hpp"
#include "materials/gravity.hpp"
#include "rft/alpha.hpp"
#include "rft/analysis.hpp"
#include "rft/vtp.hpp"

namespace helica {

using nlohmann::json;

namespace {


json vec_json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

std::vector<double> read_list(const ConfigTable& t, const char* key) { return t.get_doubles(key); }

}  // namespace

RftConfig read_rft_config(const ConfigTable* t) {
  RftConfig c;
  c.zeta_source = "preset glass_beads (default medium)";
  if (!t) return c;
  const std::string model = t->get_string("model", "treers2021");
  if (auto m = parse_rft_model(model)) {
    c.settings.model = *m;
  } else {
    t->fail("model", fmt::format("must be \"li2013_2d\" or \"treers2021\", got \"{}\"", model));
  }
  std::map<std::string, double> table_zeta;
  if (t->has("coefficients_file")) {
    const std::filesystem::path p(t->get_path("coefficients_file"));
    try {
      const RftTable tab = read_rft_table(p.string());
      c.settings.coefficients = tab.coefficients;
      table_zeta = tab.zeta;
      c.coefficient_source = p.lexically_normal().string();
    } catch (const Error& e) {
      t->fail("coefficients_file", e.what());
    }
  }
  const std::string medium = t->get_string("medium", "");
  const bool has_zeta = t->has("zeta");
  auto pen = t->table("penetration_test");
  if (has_zeta && pen) t->fail("zeta", "give either zeta or [rft.penetration_test], not both");
  if (has_zeta) {
    // zeta is quoted in N/cm^3 in the literature and the spec; SI inside.
    const double z = t->require_positive("zeta");
    if (z > 1e3) t->fail("zeta", fmt::format("{} N/cm^3 is implausibly large (glass beads: 0.33)", z));
    c.settings.zeta = z * kNewtonPerCubicCm;
    c.settings.medium = medium.empty() ? "custom" : medium;
    c.zeta_source = "config key zeta (N/cm^3)";
  } else if (pen) {
    const double area = pen->require_positive("area");
    try {
      if (pen->has("slope")) {
        if (pen->has("force") || pen->has("depth")) {
          pen->fail("slope", "give either slope or force and depth, not both");
        }
        c.settings.zeta = zeta_from_penetration_slope(pen->require_positive("slope"), area);
        c.zeta_source = "penetration test: slope / area (plate pushed down, alpha_z(0, pi/2) = 1)";
      } else {
        c.settings.zeta = zeta_from_penetration(pen->require_positive("force"),
                                                pen->require_positive("depth"), area);
        c.zeta_source = "penetration test: force / (depth area) (plate pushed down, alpha_z(0, pi/2) = 1)";
      }
    } catch (const Error& e) {
      if (std::string(e.what()).find("[rft.penetration_test]") != std::string::npos) throw;
      pen->fail("", e.what());
    }
    pen->finish();
    c.settings.medium = medium.empty() ? "measured" : medium;
  } else {
    const std::string name = medium.empty() ? "glass_beads" : medium;
    std::optional<double> z;
    if (auto it = table_zeta.find(name); it != table_zeta.end()) {
      z = it->second;
      c.zeta_source = "coefficients_file zeta_" + name;
    } else if ((z = rft_zeta_preset(name))) {
      c.zeta_source = "preset " + name;
    }
    if (!z) {
      std::vector<std::string> names = rft_medium_names();
      for (const auto& [k, v] : table_zeta) names.push_back(k);
      const std::string hint = closest_match(name, names);
      t->fail("medium", fmt::format("no RFT zeta for medium \"{}\"{}; give zeta (N/cm^3) or "
                                    "[rft.penetration_test] for other media",
                                    name, hint.empty() ? "" : fmt::format(" (did you mean \"{}\"?)", hint)));
    }
    c.settings.zeta = *z;
    c.settings.medium = name;
  }
  if (t->has("in_plane_alpha")) {
    const double a = t->get_double("in_plane_alpha", 0.0);
    if (!(a >= 0.0) || a > 10.0) t->fail("in_plane_alpha", fmt::format("must be in [0, 10] (dimensionless), got {}", a));
    c.settings.in_plane_alpha = a;
  }
  c.surface = read_free_surface(*t);
  c.two_sided = t->get_bool("two_sided", false);
  c.screw_surface = t->get_string("screw_surface", "solid");
  if (c.screw_surface != "solid" && c.screw_surface != "blades") {
    t->fail("screw_surface", fmt::format("must be \"solid\" or \"blades\", got \"{}\"", c.screw_surface));
  }
  const long long slices = t->get_int("slices", c.slices);
  if (slices < 1 || slices > 10000) t->fail("slices", fmt::format("must be 1..10000, got {}", slices));
  c.slices = static_cast<int>(slices);
  const long long roll = t->get_int("roll_steps", c.roll_steps);
  if (roll < 2 || roll > 100000 || roll % 2 != 0) {
    t->fail("roll_steps", fmt::format("must be an even number in 2..100000 (the N1 shift is half a turn), got {}", roll));
  }
  c.roll_steps = static_cast<int>(roll);
  if (t->has("wheel_roll_steps")) {
    const long long w = t->get_int("wheel_roll_steps", 8);
    if (w < 1 || w > 100000) t->fail("wheel_roll_steps", fmt::format("must be 1..100000, got {}", w));
    c.wheel_roll_steps = static_cast<int>(w);
  }
  c.convergence = t->get_bool("convergence", true);
  c.gravity_scaling = t->get_bool("gravity_scaling", false);
  if (auto sw = t->table("sweep")) {
    c.sweep_depth = read_list(*sw, "depth");
    c.sweep_rpm = read_list(*sw, "rpm");
    c.sweep_slip = read_list(*sw, "slip");
    for (double s : c.sweep_slip) {
      if (!(s > -1.0 && s <= 1.0)) sw->fail("slip", fmt::format("every slip must be in (-1, 1], got {}", s));
    }
    for (double r : c.sweep_rpm) {
      if (r == 0.0 || std::abs(r) > 1e5) sw->fail("rpm", fmt::format("every rpm must be non-zero and below 1e5, got {}", r));
    }
    c.compare_blades = sw->get_bool("compare_blades", true);
    sw->finish();
  }
  t->finish();
  return c;
}

namespace {

struct MotionConfig {
  Vec3 velocity = Vec3::Zero();
  bool has_velocity = false;
  double rpm = 0.0;
  std::optional<double> slip, sinkage, load;
};

MotionConfig read_motion(const ConfigTable& root) {
  MotionConfig m;
  auto t = root.table("motion");
  if (!t) return m;
  m.has_velocity = t->has("velocity");
  m.velocity = t->get_vec3("velocity", Vec3::Zero());
  m.rpm = t->get_double("rpm", 0.0);
  if (std::abs(m.rpm) > 1e5) t->fail("rpm", fmt::format("{} rpm is out of range", m.rpm));
  if (t->has("slip")) {
    const double s = t->get_double("slip", 0.0);
    if (!(s > -1.0 && s <= 1.0)) t->fail("slip", fmt::format("must be in (-1, 1] (1 - V / (omega R)), got {}", s));
    m.slip = s;
  }
  if (t->has("sinkage")) m.sinkage = t->get_in_range("sinkage", 0.0, 0.0, 10.0, false, false);
  if (t->has("load") && t->has("load_mass")) t->fail("load_mass", "give either load (N) or load_mass (kg), not both");
  if (t->has("load")) m.load = t->require_positive("load");
  if (t->has("load_mass")) {
    const double mass = t->require_positive("load_mass");
    double g = 9.81;
    if (auto env = root.table("environment")) g = gravity_from_config(*env).norm();
    if (!(g > 0.0)) t->fail("load_mass", "needs a non-zero gravity in [environment]");
    m.load = mass * g;
  }
  if (m.sinkage && m.load) t->fail("load", "give either sinkage (m) or load (N), not both: load solves for the sinkage");
  t->finish();
  return m;
}

// |now - before| / |now|, with `floor` keeping quantities that are zero by symmetry (and
// only rounding noise in practice) from showing huge relative changes.
double rel_change(double now, double before, double floor = 1e-300) {
  return std::abs(now - before) / std::max(std::abs(now), floor);
}

json axis_load_json(const AxisLoad& a) {
  return json{{"force_N", vec_json(a.force)},
              {"torque_Nm", vec_json(a.torque)},
              {"axial_force_N", a.axial_force},
              {"axial_torque_Nm", a.axial_torque},
              {"spin_power_W", a.spin_power},
              {"tow_power_W", a.tow_power},
              {"active_plates", a.active_plates}};
}

// Adding +0.0 turns a negative zero into +0 so reports never print "-0".
double nz(double x) { return x + 0.0; }

std::string load_lines(const AxisLoad& a, const std::string& indent) {
  return fmt::format(
      "{0}force   [N]   = ({1:+.5g}, {2:+.5g}, {3:+.5g})\n"
      "{0}torque  [N m] = ({4:+.5g}, {5:+.5g}, {6:+.5g})  about the body origin\n"
      "{0}along the spin axis: force {7:+.5g} N, torque {8:+.5g} N m\n"
      "{0}power: spin {9:.5g} W, tow {10:.5g} W, total {11:.5g} W   ({12} active plates)\n",
      indent, nz(a.force.x()), nz(a.force.y()), nz(a.force.z()), nz(a.torque.x()), nz(a.torque.y()),
      nz(a.torque.z()), nz(a.axial_force), nz(a.axial_torque), nz(a.spin_power), nz(a.tow_power),
      nz(a.spin_power + a.tow_power), a.active_plates);
}

TriangleMesh blade_surfaces(const ScrewParams& s) {
  TriangleMesh m;
  for (int b = 0; b < s.blades; ++b) m.append(make_screw_blade_surface(s, b));
  return m;
}

double top_z(const TriangleMesh& mesh, const Pose& pose) {
  double top = -1e300;
  for (const auto& v : mesh.vertices) top = std::max(top, pose.to_world(v).z());
  return top;
}

struct ScrewBodies {
  RftBody full;
  RftBody blades;
};

ScrewBodies screw_bodies(const ScrewParams& s, const RftConfig& cfg) {
  TriangleMesh blades = blade_surfaces(s);
  if (cfg.screw_surface == "blades") return {RftBody(blades, true), RftBody(blades, true)};
  return {RftBody(make_screw_mesh(s)), RftBody(std::move(blades), true)};
}

ScrewCurve sweep_screw(const ScrewBodies& b, const Pose& pose, const SpinMotion& m,
                       const RftConfig& cfg, const ScrewParams& s) {
  ScrewSweepInput in;
  in.full_body = &b.full;
  in.blade_body = &b.blades;
  in.pose = pose;
  in.motion = m;
  in.surface = cfg.surface;
  in.settings = cfg.settings;
  in.half_length = 0.5 * s.length;
  in.slices = cfg.slices;
  in.roll_steps = cfg.roll_steps;
  return screw_roll_sweep(in);
}

json curve_means_json(const ScrewCurve& c) {
  return json{{"full_rft", axis_load_json(c.full_mean)},
              {"study_thrust_N", c.study_thrust_mean},
              {"study_outward_N", c.study_outward_mean}};
}

void run_screw(const BodyShape& body, const Pose& pose, const SpinMotion& m, const RftConfig& cfg,
               json& out, std::string& rep, std::vector<PlateState>& plates, RftBody*& vtk_body,
               std::optional<RftBody>& keep) {
  const ScrewParams& s = *body.screw;
  ScrewBodies b = screw_bodies(s, cfg);
  RftEvaluator ev(b.full, cfg.settings);
  const RftLoad at_pose = ev.evaluate(pose, m.velocity, m.angular_velocity(), cfg.surface, &plates);
  const AxisLoad al = axis_load(at_pose, m);
  const StudyScrewLoad study = study_screw_load(b.blades, pose, m, cfg.surface, cfg.settings,
                                                0.5 * s.length, cfg.slices);
  const ScrewCurve curve = sweep_screw(b, pose, m, cfg, s);
  json j;
  j["params"] = {{"name", s.name},           {"pitch_m", s.pitch},
                 {"outer_radius_m", s.outer_radius}, {"inner_radius_m", s.inner_radius},
                 {"length_m", s.length},     {"blades", s.blades},
                 {"helix_angle_deg", helix_angle_deg(s)},
                 {"segments_per_turn", s.segments_per_turn}, {"radial_segments", s.radial_segments}};
  j["full_rft_surface"] = cfg.screw_surface == "blades" ? "blade mid-surfaces (two-sided)"
                                                         : "solid mesh (blades, hub, cone)";
  j["at_pose"] = {{"full_rft", axis_load_json(al)},
                  {"study_thrust_N", study.thrust},
                  {"study_outward_N", study.outward},
                  {"study_outward_vector_N", vec_json(study.outward_vector)}};
  j["turn_average"] = curve_means_json(curve);
  j["turn_average"]["roll_steps"] = cfg.roll_steps;
  json slices = json::array();
  for (int k = 0; k < cfg.slices; ++k) {
    const double centre = -0.5 * s.length + (k + 0.5) * s.length / cfg.slices;
    slices.push_back({{"axial_centre_m", centre},
                      {"full_thrust_N", curve.full_slice_mean[k]},
                      {"study_thrust_N", curve.study_slice_mean[k]}});
  }
  j["slices"] = slices;
  json roll = json::array();
  for (std::size_t k = 0; k < curve.roll_rad.size(); ++k) {
    roll.push_back({{"roll_deg", rad_to_deg(curve.roll_rad[k])},
                    {"full_thrust_N", curve.full[k].axial_force},
                    {"full_vertical_N", curve.full[k].force.z()},
                    {"full_axial_torque_Nm", curve.full[k].axial_torque},
                    {"study_thrust_N", curve.study[k].thrust}});
  }
  j["roll_curve"] = roll;

  rep += fmt::format("Screw {} (pitch {:.4g} m, r_o {:.4g} m, r_i {:.4g} m, length {:.4g} m, N{}; helix angle {:.1f} deg)\n",
                     s.name.empty() ? "(unnamed)" : s.name, s.pitch, s.outer_radius, s.inner_radius,
                     s.length, s.blades, helix_angle_deg(s));
  rep += fmt::format("  at the given pose, full RFT on the {}:\n", j["full_rft_surface"].get<std::string>());
  rep += load_lines(al, "    ");
  rep += fmt::format("  study variant (gamma = 0, beta = blade-normal tilt from the axis): thrust {:+.5g} N, outward {:.5g} N\n",
                     study.thrust, study.outward);
  rep += fmt::format("  mean over one turn ({} roll steps): full thrust {:+.5g} N, vertical {:+.5g} N, "
                     "spin torque {:+.5g} N m, spin power {:.5g} W; study thrust {:+.5g} N, outward {:.5g} N\n",
                     cfg.roll_steps, curve.full_mean.axial_force, curve.full_mean.force.z(),
                     curve.full_mean.axial_torque, curve.full_mean.spin_power, curve.study_thrust_mean,
                     curve.study_outward_mean);
  rep += "  thrust per axial slice (turn average):\n    centre [m]   full [N]   study [N]\n";
  for (int k = 0; k < cfg.slices; ++k) {
    rep += fmt::format("    {:+9.4f} {:10.4g} {:10.4g}\n", slices[k]["axial_centre_m"].get<double>(),
                       curve.full_slice_mean[k], curve.study_slice_mean[k]);
  }

  if (cfg.compare_blades) {
    json cmp;
    ScrewParams s1 = s, s2 = s;
    s1.blades = 1;
    s2.blades = 2;
    const ScrewBodies b1 = screw_bodies(s1, cfg), b2 = screw_bodies(s2, cfg);
    const ScrewCurve c1 = sweep_screw(b1, pose, m, cfg, s1), c2 = sweep_screw(b2, pose, m, cfg, s2);
    std::vector<double> f1, st1;
    for (const auto& a : c1.full) f1.push_back(a.axial_force);
    for (const auto& a : c1.study) st1.push_back(a.thrust);
    const auto f1s = half_turn_shifted_sum(f1), st1s = half_turn_shifted_sum(st1);
    json rows = json::array();
    double dev_full = 0.0, dev_study = 0.0;
    for (std::size_t k = 0; k < f1.size(); ++k) {
      rows.push_back({{"roll_deg", rad_to_deg(c1.roll_rad[k])},
                      {"n1_full_N", f1[k]}, {"n2_full_N", c2.full[k].axial_force}, {"n1_shifted_sum_full_N", f1s[k]},
                      {"n1_study_N", st1[k]}, {"n2_study_N", c2.study[k].thrust}, {"n1_shifted_sum_study_N", st1s[k]}});
      dev_full = std::max(dev_full, std::abs(f1s[k] - c2.full[k].axial_force));
      dev_study = std::max(dev_study, std::abs(st1s[k] - c2.study[k].thrust));
    }
    cmp["roll_curve"] = rows;
    cmp["mean"] = {{"n1_full_N", c1.full_mean.axial_force}, {"n2_full_N", c2.full_mean.axial_force},
                   {"n2_over_n1_full", c2.full_mean.axial_force / c1.full_mean.axial_force},
                   {"n1_study_N", c1.study_thrust_mean}, {"n2_study_N", c2.study_thrust_mean},
                   {"n2_over_n1_study", c2.study_thrust_mean / c1.study_thrust_mean},
                   {"max_abs_shifted_sum_minus_n2_full_N", dev_full},
                   {"max_abs_shifted_sum_minus_n2_study_N", dev_study}};
    cmp["note"] = "RFT sums plates independently, so N1 + shifted N1 equals N2 up to meshing and "
                  "N2/N1 = 2; DEM shows the blades do not superpose";
    j["blades_comparison"] = cmp;
    rep += fmt::format("  N1 vs N2 (turn means): full {:+.5g} / {:+.5g} N (ratio {:.3f}); study {:+.5g} / {:+.5g} N "
                       "(ratio {:.3f}); max |N1 + shifted N1 - N2|: full {:.3g} N, study {:.3g} N\n",
                       c1.full_mean.axial_force, c2.full_mean.axial_force,
                       c2.full_mean.axial_force / c1.full_mean.axial_force, c1.study_thrust_mean,
                       c2.study_thrust_mean, c2.study_thrust_mean / c1.study_thrust_mean, dev_full, dev_study);
  }

  const std::vector<double> depths = cfg.sweep_depth.empty() ? std::vector<double>{0.0, 0.04} : cfg.sweep_depth;
  json drows = json::array();
  rep += "  depth sweep (depth of the screw top below the surface; turn means):\n"
         "    depth [m]  full thrust [N]  vertical [N]  spin torque [N m]  spin power [W]  study thrust [N]  study outward [N]\n";
  for (double d : depths) {
    Pose p = pose;
    const double surf = cfg.surface.height(p.position.x(), p.position.y());
    p.position.z() += surf - d - top_z(b.full.mesh(), pose);
    const ScrewCurve c = sweep_screw(b, p, m, cfg, s);
    drows.push_back({{"depth_m", d}, {"origin_z_m", p.position.z()}, {"turn_average", curve_means_json(c)}});
    rep += fmt::format("    {:9.4f}  {:15.5g}  {:12.5g}  {:17.5g}  {:14.5g}  {:16.5g}  {:17.5g}\n", d,
                       c.full_mean.axial_force, c.full_mean.force.z(), c.full_mean.axial_torque,
                       c.full_mean.spin_power, c.study_thrust_mean, c.study_outward_mean);
  }
  j["depth_sweep"] = drows;
  if (!cfg.sweep_slip.empty()) {
    // Screw advancing along its axis at V = (1 - i) p f (SPEC 8 slip), the way a pontoon
    // moves; a right-handed screw with positive spin advances along +a.
    if (m.omega == 0.0) throw Error("[rft.sweep] slip for a screw needs a non-zero [motion] rpm");
    const double v_no_slip = (s.right_handed ? 1.0 : -1.0) * m.omega / (2.0 * kPi) * s.pitch;
    json srows = json::array();
    rep += "  slip sweep (screw advancing along its axis at (1 - slip) p f; turn means):\n"
           "    slip    speed [m/s]  full thrust [N]  vertical [N]  spin torque [N m]  spin power [W]  tow power [W]\n";
    const auto thrust_at = [&](double i) {
      SpinMotion mm = m;
      mm.velocity = (1.0 - i) * v_no_slip * m.axis;
      return sweep_screw(b, pose, mm, cfg, s);
    };
    std::vector<double> slips = cfg.sweep_slip, thrusts;
    for (double i : slips) {
      const ScrewCurve c = thrust_at(i);
      thrusts.push_back(c.full_mean.axial_force);
      srows.push_back({{"slip", i}, {"speed_m_s", (1.0 - i) * v_no_slip}, {"turn_average", curve_means_json(c)}});
      rep += fmt::format("    {:6.3f}  {:11.5g}  {:15.5g}  {:12.5g}  {:17.5g}  {:14.5g}  {:13.5g}\n", i,
                         (1.0 - i) * v_no_slip, c.full_mean.axial_force, c.full_mean.force.z(),
                         c.full_mean.axial_torque, c.full_mean.spin_power, c.full_mean.tow_power);
    }
    j["slip_sweep"] = srows;
    // Slip at which the full plate sum gives no net thrust: the free-running speed of a
    // screw that only has to overcome itself (bisection between the bracketing sweep points).
    for (std::size_t k = 0; k + 1 < slips.size(); ++k) {
      if (thrusts[k] == 0.0 || (thrusts[k] > 0.0) == (thrusts[k + 1] > 0.0)) continue;
      // Illinois regula falsi: thrust is smooth and nearly linear in slip, so a few
      // evaluations (each a full turn sweep) pin the root to 1e-7 in slip.
      double a = slips[k], b = slips[k + 1], fa = thrusts[k], fb = thrusts[k + 1], root = a;
      int side = 0;
      for (int it = 0; it < 40; ++it) {
        root = (a * fb - b * fa) / (fb - fa);
        if (std::abs(b - a) < 1e-7) break;
        const double fr = thrust_at(root).full_mean.axial_force;
        if (fr == 0.0) break;
        if ((fr > 0.0) == (fb > 0.0)) {
          b = root;
          fb = fr;
          if (side == -1) fa *= 0.5;
          side = -1;
        } else {
          a = root;
          fa = fr;
          if (side == 1) fb *= 0.5;
          side = 1;
        }
        if (std::abs(fr) < 1e-9 * std::max(std::abs(thrusts[k]), std::abs(thrusts[k + 1]))) break;
      }
      j["zero_thrust_slip"] = root;
      rep += fmt::format("    full plate sum gives zero thrust at slip {:.4f}\n", root);
      break;
    }
  }
  if (!cfg.sweep_rpm.empty()) {
    json rrows = json::array();
    rep += "  speed sweep (at the given pose; turn means):\n    rpm      full thrust [N]  spin torque [N m]  spin power [W]  study thrust [N]\n";
    for (double rpm : cfg.sweep_rpm) {
      SpinMotion mm = m;
      mm.omega = rpm_to_rad_s(rpm);
      const ScrewCurve c = sweep_screw(b, pose, mm, cfg, s);
      rrows.push_back({{"rpm", rpm}, {"turn_average", curve_means_json(c)}});
      rep += fmt::format("    {:7.2f}  {:15.5g}  {:17.5g}  {:14.5g}  {:16.5g}\n", rpm, c.full_mean.axial_force,
                         c.full_mean.axial_torque, c.full_mean.spin_power, c.study_thrust_mean);
    }
    j["speed_sweep"] = rrows;
  }
  if (cfg.convergence) {
    json levels = json::array();
    double pf = 0, pt = 0, ps = 0;
    rep += "  plate-count convergence (turn means; resolution doubled each level):\n"
           "    plates    full thrust [N]  change   spin torque [N m]  change   study thrust [N]  change\n";
    for (int f : {1, 2, 4}) {
      ScrewParams sf = s;
      sf.segments_per_turn = s.segments_per_turn * f;
      sf.radial_segments = s.radial_segments * f;
      const ScrewBodies bf = screw_bodies(sf, cfg);
      const ScrewCurve c = sweep_screw(bf, pose, m, cfg, sf);
      json row{{"segments_per_turn", sf.segments_per_turn}, {"radial_segments", sf.radial_segments},
               {"plates", bf.full.size()}, {"full_thrust_N", c.full_mean.axial_force},
               {"full_axial_torque_Nm", c.full_mean.axial_torque}, {"study_thrust_N", c.study_thrust_mean}};
      std::string ch = "     -  ", ct = "     -  ", cs = "     -";
      if (f > 1) {
        row["rel_change_full_thrust"] = rel_change(c.full_mean.axial_force, pf);
        row["rel_change_full_torque"] = rel_change(c.full_mean.axial_torque, pt);
        row["rel_change_study_thrust"] = rel_change(c.study_thrust_mean, ps);
        ch = fmt::format("{:7.2e}", rel_change(c.full_mean.axial_force, pf));
        ct = fmt::format("{:7.2e}", rel_change(c.full_mean.axial_torque, pt));
        cs = fmt::format("{:7.2e}", rel_change(c.study_thrust_mean, ps));
      }
      rep += fmt::format("    {:8}  {:15.5g}  {}  {:17.5g}  {}  {:16.5g}  {}\n", bf.full.size(),
                         c.full_mean.axial_force, ch, c.full_mean.axial_torque, ct, c.study_thrust_mean, cs);
      pf = c.full_mean.axial_force;
      pt = c.full_mean.axial_torque;
      ps = c.study_thrust_mean;
      levels.push_back(row);
    }
    out["convergence"] = {{"method", "regenerated screw at 1x, 2x, 4x segments_per_turn and radial_segments"},
                          {"levels", levels}};
  }
  out[body_kind_name(BodyKind::screw)] = j;
  out["result"] = axis_load_json(al);
  keep.emplace(std::move(b.full));
  vtk_body = &*keep;
}

WheelInput wheel_input(const RftBody& body, const WheelParams& w, const Pose& pose, const SpinMotion& m,
                       const RftConfig& cfg) {
  WheelInput in;
  in.body = &body;
  in.wheel = w;
  in.pose = pose;
  in.axis = m.axis;
  in.omega = m.omega;
  in.surface = cfg.surface;
  in.settings = cfg.settings;
  in.roll_steps = cfg.wheel_roll_steps.value_or(8);
  return in;
}

json wheel_state_json(const WheelState& s) {
  return json{{"slip", s.slip},
              {"sinkage_m", s.sinkage},
              {"speed_m_s", s.speed},
              {"force_N", vec_json(s.force)},
              {"drawbar_pull_N", s.drawbar_pull},
              {"vertical_load_N", s.vertical_load},
              {"lateral_force_N", s.lateral_force},
              {"motor_torque_Nm", s.motor_torque},
              {"power_W", s.power},
              {"tow_power_W", s.tow_power}};
}

void run_wheel(const BodyShape& body, const Pose& pose, const SpinMotion& m, const MotionConfig& mc,
               const ConfigTable& root, const RftConfig& cfg, json& out, std::string& rep,
               std::vector<PlateState>& plates, Pose& vtk_pose, RftBody*& vtk_body,
               std::optional<RftBody>& keep) {
  const WheelParams& w = *body.wheel;
  auto motion_t = root.table("motion");
  if (!motion_t) root.fail("motion", "a wheel needs [motion] with rpm, slip and sinkage or load");
  if (m.omega == 0.0) motion_t->fail("rpm", "a wheel needs a non-zero rpm");
  if (mc.has_velocity) {
    motion_t->fail("velocity", "for a wheel the travel speed follows from rpm and slip: give slip instead");
  }
  if (!mc.slip && cfg.sweep_slip.empty()) motion_t->fail("slip", "is required for a wheel (or give [rft.sweep] slip)");
  if (!mc.sinkage && !mc.load) motion_t->fail("sinkage", "a wheel needs sinkage (m) or load (N) to solve for it");
  const double slip = mc.slip ? *mc.slip : cfg.sweep_slip.front();
  keep.emplace(body.mesh);
  const RftBody& rb = *keep;
  const WheelInput in = wheel_input(rb, w, pose, m, cfg);
  const auto solve = [&](const WheelInput& wi, double i) {
    return mc.load ? wheel_equilibrium(wi, i, *mc.load) : wheel_rolling(wi, i, *mc.sinkage);
  };
  const WheelState st = solve(in, slip);
  // Field at the operating point, roll 0.
  vtk_pose = pose;
  vtk_pose.position.z() = cfg.surface.height(pose.position.x(), pose.position.y()) + w.radius() - st.sinkage;
  RftEvaluator ev(rb, cfg.settings);
  const Vec3 V = st.speed * wheel_travel_direction(m.axis, m.omega);
  const RftLoad L = ev.evaluate(vtk_pose, V, m.angular_velocity(), cfg.surface, &plates);
  SpinMotion mv = m;
  mv.velocity = V;
  vtk_body = &*keep;
  json j;
  j["params"] = {{"name", w.name}, {"diameter_m", w.diameter}, {"width_m", w.width},
                 {"grousers", to_string(w.grousers)}, {"grouser_count", w.grouser_count},
                 {"grouser_height_m", w.grouser_height}, {"circumferential_segments", w.circumferential_segments}};
  j["mode"] = mc.load ? "equilibrium sinkage for the given load" : "given sinkage";
  if (mc.load) j["load_N"] = *mc.load;
  j["roll_average_steps"] = in.roll_steps;
  j["operating_point"] = wheel_state_json(st);
  rep += fmt::format("Wheel {} (diameter {:.4g} m, width {:.4g} m, grousers {} x{} h {:.4g} m) at {:.4g} rpm\n",
                     w.name.empty() ? "(unnamed)" : w.name, w.diameter, w.width, to_string(w.grousers),
                     w.grouser_count, w.grouser_height, rad_s_to_rpm(m.omega));
  rep += fmt::format("  {}: slip {:.3f}, sinkage {:.5g} m, speed {:.5g} m/s\n", j["mode"].get<std::string>(), slip,
                     st.sinkage, st.speed);
  rep += fmt::format("  drawbar pull {:+.5g} N, vertical load {:.5g} N, lateral {:+.4g} N, motor torque {:.5g} N m, "
                     "power {:.5g} W (roll average)\n",
                     st.drawbar_pull, st.vertical_load, st.lateral_force, st.motor_torque, st.power);
  const std::vector<double> slips = cfg.sweep_slip;
  if (!slips.empty()) {
    json rows = json::array();
    rep += "  slip sweep:\n    slip    sinkage [m]  drawbar pull [N]  vertical [N]  torque [N m]  power [W]\n";
    for (double i : slips) {
      const WheelState s = solve(in, i);
      rows.push_back(wheel_state_json(s));
      rep += fmt::format("    {:6.3f}  {:11.5g}  {:16.5g}  {:12.5g}  {:12.5g}  {:9.5g}\n", i, s.sinkage,
                         s.drawbar_pull, s.vertical_load, s.motor_torque, s.power);
    }
    j["slip_sweep"] = rows;
  }
  if (cfg.convergence) {
    json levels = json::array();
    WheelState prev;
    rep += "  plate-count convergence (circumferential segments doubled each level):\n"
           "    plates    sinkage [m]  vertical [N]  drawbar pull [N]  change   torque [N m]  change\n";
    for (int f : {1, 2, 4}) {
      WheelParams wf = w;
      wf.circumferential_segments = w.circumferential_segments * f;
      const RftBody bf(make_wheel_mesh(wf));
      const WheelState s = solve(wheel_input(bf, wf, pose, m, cfg), slip);
      json row = wheel_state_json(s);
      row["plates"] = bf.size();
      row["circumferential_segments"] = wf.circumferential_segments;
      std::string cd = "     -  ", ct = "     -";
      if (f > 1) {
        row["rel_change_drawbar_pull"] = rel_change(s.drawbar_pull, prev.drawbar_pull);
        row["rel_change_torque"] = rel_change(s.motor_torque, prev.motor_torque);
        row["rel_change_sinkage"] = rel_change(s.sinkage, prev.sinkage);
        cd = fmt::format("{:7.2e}", rel_change(s.drawbar_pull, prev.drawbar_pull));
        ct = fmt::format("{:7.2e}", rel_change(s.motor_torque, prev.motor_torque));
      }
      rep += fmt::format("    {:8}  {:11.5g}  {:12.5g}  {:16.5g}  {}  {:12.5g}  {}\n", bf.size(), s.sinkage,
                         s.vertical_load, s.drawbar_pull, cd, s.motor_torque, ct);
      prev = s;
      levels.push_back(row);
    }
    out["convergence"] = {{"method", "regenerated wheel at 1x, 2x, 4x circumferential_segments"}, {"levels", levels}};
  }
  out[body_kind_name(BodyKind::wheel)] = j;
  out["result"] = axis_load_json(axis_load(L, mv));
  out["result"]["note"] = "single evaluation at roll 0 (the field written to --vtk); wheel.operating_point is roll-averaged";
}

void run_mesh(const BodyShape& body, const Pose& pose, const SpinMotion& m, const RftConfig& cfg, json& out,
              std::string& rep, std::vector<PlateState>& plates, RftBody*& vtk_body, std::optional<RftBody>& keep) {
  keep.emplace(body.mesh, cfg.two_sided);
  RftEvaluator ev(*keep, cfg.settings);
  const RftLoad L = ev.evaluate(pose, m.velocity, m.angular_velocity(), cfg.surface, &plates);
  const AxisLoad a = axis_load(L, m);
  vtk_body = &*keep;
  out["result"] = axis_load_json(a);
  out[body_kind_name(BodyKind::mesh)] = {{"file", body.mesh_file}, {"scale", body.mesh_scale}, {"two_sided", cfg.two_sided}};
  rep += fmt::format("Mesh {} ({} triangles{})\n", body.mesh_file, body.mesh.size(), cfg.two_sided ? ", two-sided" : "");
  rep += load_lines(a, "  ");
  if (cfg.convergence) {
    json levels = json::array();
    TriangleMesh mesh = body.mesh;
    AxisLoad prev;
    rep += "  plate-count convergence (midpoint subdivision, 4x plates per level):\n"
           "    plates     |F| [N]      change    axial torque [N m]  change\n";
    for (int level = 0; level < 3; ++level) {
      if (level > 0) {
        if (mesh.size() * 4 > 4000000) break;
        mesh = subdivide_mesh(mesh);
      }
      const RftBody b(mesh, cfg.two_sided);
      const AxisLoad x = axis_load(RftEvaluator(b, cfg.settings).evaluate(pose, m.velocity, m.angular_velocity(), cfg.surface), m);
      double radius = 0.0;
      for (const auto& v : mesh.vertices) radius = std::max(radius, v.norm());
      const double torque_floor = 1e-9 * std::max(x.force.norm(), 1e-300) * std::max(radius, 1e-300);
      json row{{"plates", b.size()}, {"force_N", vec_json(x.force)}, {"axial_torque_Nm", x.axial_torque}};
      std::string cf = "     -  ", ct = "     -";
      if (level > 0) {
        const double df = (x.force - prev.force).norm() / std::max(x.force.norm(), 1e-300);
        row["rel_change_force"] = df;
        row["rel_change_axial_torque"] = rel_change(x.axial_torque, prev.axial_torque, torque_floor);
        cf = fmt::format("{:7.2e}", df);
        ct = fmt::format("{:7.2e}", rel_change(x.axial_torque, prev.axial_torque, torque_floor));
      }
      rep += fmt::format("    {:8}  {:11.5g}  {}  {:18.5g}  {}\n", b.size(), x.force.norm(), cf, x.axial_torque, ct);
      prev = x;
      levels.push_back(row);
    }
    out["convergence"] = {{"method", "midpoint subdivision of every triangle (same surface, finer plates)"},
                          {"levels", levels}};
  }
}

}  // namespace

RftRunOutput run_rft(const RftRunOptions& opt) {
  ConfigDocument doc = ConfigDocument::from_file(opt.config_path);
  const ConfigTable& root = doc.root();
  check_top_level(root);
  auto rft_t = root.table("rft");
  RftConfig cfg = read_rft_config(rft_t ? &*rft_t : nullptr);
  if (opt.model) {
    auto m = parse_rft_model(*opt.model);
    if (!m) throw Error(fmt::format("--model: must be \"li2013_2d\" or \"treers2021\", got \"{}\"", *opt.model));
    cfg.settings.model = *m;
  }
  if (opt.convergence) cfg.convergence = *opt.convergence;
  double gravity = 9.81;
  if (auto env = root.table("environment")) gravity = gravity_from_config(*env).norm();
  std::string gravity_note;
  if (cfg.gravity_scaling) {
    if (!(gravity > 0.0)) root.require_table("rft").fail("gravity_scaling", "needs a non-zero [environment] gravity");
    cfg.settings.zeta *= gravity / 9.81;
    cfg.zeta_source += fmt::format("; scaled by |g| / 9.81 = {:.4g} (gravity_scaling)", gravity / 9.81);
  } else if (std::abs(gravity - 9.81) > 1e-6) {
    gravity_note = fmt::format("  note: [environment] gravity is {:.4g} m/s^2 but zeta is used as given (an Earth "
                               "value); set [rft] gravity_scaling = true to scale it by |g| / 9.81\n", gravity);
  }
  const BodyShape body = read_body_shape(root);
  Pose pose;
  if (auto pt = root.table("pose")) {
    pose = read_pose(*pt, body.spin_axis);
  } else {
    pose = make_pose(Vec3::Zero(), body.spin_axis, body.spin_axis, 0.0);
  }
  const MotionConfig mc = read_motion(root);
  SpinMotion m;
  m.axis = pose.rotate(body.spin_axis).normalized();
  m.omega = rpm_to_rad_s(mc.rpm);
  m.velocity = mc.velocity;
  if (body.kind != BodyKind::wheel && (mc.slip || mc.sinkage || mc.load)) {
    root.require_table("motion").fail(mc.slip ? "slip" : (mc.sinkage ? "sinkage" : "load"),
                                      "is only used for a [wheel] body");
  }

  json out;
  out["tool"] = "helica rft";
  out["config"] = opt.config_path;
  out["config_hash"] = doc.content_hash();
  out["model"] = {{"name", rft_model_name(cfg.settings.model)},
                  {"description", rft_model_description(cfg.settings.model)}};
  const RftCoefficients& c = cfg.settings.coefficients;
  out["medium"] = {{"name", cfg.settings.medium},
                   {"zeta_N_per_cm3", cfg.settings.zeta / kNewtonPerCubicCm},
                   {"zeta_N_per_m3", cfg.settings.zeta},
                   {"zeta_source", cfg.zeta_source},
                   {"coefficients_source", cfg.coefficient_source},
                   {"coefficients", {{"A00", c.A00}, {"A10", c.A10}, {"B11", c.B11}, {"B01", c.B01}, {"B-11", c.Bm11},
                                     {"C11", c.C11}, {"C01", c.C01}, {"C-11", c.Cm11}, {"D10", c.D10}}},
                   {"in_plane_alpha", cfg.settings.sliding_alpha()}};
  if (cfg.surface.is_plane()) {
    out["surface"] = {{"kind", "plane"}, {"z_m", cfg.surface.plane_z()}};
  } else {
    out["surface"] = {{"kind", "height_field"}, {"nx", cfg.surface.nx()}, {"ny", cfg.surface.ny()}};
  }
  out["body"] = {{"kind", body_kind_name(body.kind)}, {"triangles", body.mesh.size()}, {"area_m2", body.mesh.total_area()},
                 {"spin_axis_body", vec_json(body.spin_axis)}};
  out["pose"] = {{"position_m", vec_json(pose.position)}, {"spin_axis_world", vec_json(m.axis)},
                 {"orientation_wxyz", json::array({pose.orientation.w(), pose.orientation.x(),
                                                   pose.orientation.y(), pose.orientation.z()})}};
  out["motion"] = {{"velocity_m_s", vec_json(m.velocity)}, {"rpm", mc.rpm}, {"omega_rad_s", m.omega}};

  std::string rep = fmt::format("helica rft: {}\n  model: {} - {}\n  medium: {}, zeta = {:.4g} N/cm^3 ({})\n",
                                opt.config_path, rft_model_name(cfg.settings.model),
                                rft_model_description(cfg.settings.model), cfg.settings.medium,
                                cfg.settings.zeta / kNewtonPerCubicCm, cfg.zeta_source);
  rep += gravity_note;
  out["medium"]["gravity_scaling"] = cfg.gravity_scaling;
  out["gravity_m_s2"] = gravity;
  rep += cfg.surface.is_plane() ? fmt::format("  free surface: plane z = {:.4g} m\n", cfg.surface.plane_z())
                                : fmt::format("  free surface: height field {} x {}\n", cfg.surface.nx(), cfg.surface.ny());
  std::vector<PlateState> plates;
  RftBody* vtk_body = nullptr;
  std::optional<RftBody> keep;
  Pose vtk_pose = pose;
  if (body.kind == BodyKind::screw) {
    run_screw(body, pose, m, cfg, out, rep, plates, vtk_body, keep);
  } else if (body.kind == BodyKind::wheel) {
    run_wheel(body, pose, m, mc, root, cfg, out, rep, plates, vtk_pose, vtk_body, keep);
  } else {
    run_mesh(body, pose, m, cfg, out, rep, plates, vtk_body, keep);
  }
  if (opt.vtk_path) {
    write_rft_vtp(*opt.vtk_path, vtk_body->mesh(), vtk_pose, plates);
    out["vtk"] = *opt.vtk_path;
    rep += fmt::format("wrote per-plate stress field {}\n", *opt.vtk_path);
  }
  if (opt.json_path) {
    write_file_atomic(*opt.json_path, out.dump(2) + "\n");
    rep += fmt::format("wrote summary {}\n", *opt.json_path);
  }
  return {out, rep};
}

}  // namespace helica
