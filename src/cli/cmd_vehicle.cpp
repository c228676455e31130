// Vehicle (MBD-DEM) parts of the DEM subcommands; see vehicle_cli.hpp.
#include <string>

#include <fmt/format.h>

#include "cli/vehicle_cli.hpp"
#include "mbd/vehicle_cosim.hpp"

namespace helica::cli {

std::optional<CraftSpec> read_vehicle_section(const ConfigDocument& doc, DemSetup& setup) {
  if (auto vt = doc.root().table("vehicle")) return read_vehicle(*vt, setup, doc.directory());
  return std::nullopt;
}

std::unique_ptr<CoSimulator> make_vehicle_cosim(const std::optional<CraftSpec>& vehicle, const DemSetup& setup) {
  if (!vehicle) return nullptr;
  return std::make_unique<VehicleCoSimulator>(*vehicle, setup);
}

void print_vehicle_info(const CraftSpec& v) {
  fmt::print("vehicle: {} motor(s), craft mass {:.4g} kg, multibody step every {} DEM step(s), servo time constant "
             "{:.3g} s\n",
             v.motors.size(), v.craft_mass(), v.coupling_interval, v.servo_time_constant);
  for (const auto& m : v.motors) {
    fmt::print("  motor on {:<14} {:9.3f} rpm   part mass {:.4g} kg   axial inertia {:.4g} kg m^2\n", m.body, m.rpm,
               m.mass.mass, m.axis_body.dot(m.mass.inertia * m.axis_body));
  }
}

void print_vehicle_results(const nlohmann::json& v) {
  if (v.contains("error")) {
    fmt::print("  vehicle: no summary ({})\n", v["error"].get<std::string>());
    return;
  }
  fmt::print("  vehicle ({}): velocity {:.4g} m/s, lateral {:.3g} m/s, sinkage {:.4g} m, pitch {:.3g} deg, "
             "total power {:.4g} W\n",
             v["steady"].get<bool>() ? (v.contains("steady_at_fixed_tolerance") ? "steady, noise-scaled tolerance" : "steady")
                                     : "NOT steady",
             v["velocity_m_s"].get<double>(),
             v["lateral_velocity_m_s"].get<double>(), v["sinkage_m"].get<double>(), v["pitch_deg"].get<double>(),
             v["total_power_W"].get<double>());
  if (v.contains("slip")) {
    fmt::print("    no-slip velocity {:.4g} m/s, slip {:.4g}\n", v["no_slip_velocity_m_s"].get<double>(),
               v["slip"].get<double>());
  }
  for (const auto& m : v["motors"]) {
    fmt::print("    {:<14} speed {:.4g} rad/s (set {:.4g}), torque {:.4g} N m, power {:.4g} W, sinkage {:.4g} m\n",
               m["body"].get<std::string>(), m["speed_rad_s"].get<double>(), m["set_speed_rad_s"].get<double>(),
               m["torque_N_m"].get<double>(), m["power_W"].get<double>(), m["sinkage_m"].get<double>());
    if (m.value("saturated_s", 0.0) > 0) {
      const double fraction = m["saturated_fraction"].get<double>();
      fmt::print("      at max_motor_torque for {:.4g} s in all, {:.3g} % of the averaged span{}\n",
                 m["saturated_s"].get<double>(), 100 * fraction, fraction > 0 ? ": the speed was not held there" : "");
    }
  }
  fmt::print("    {}\n", v["note"].get<std::string>());
  if (v.contains("rft")) {
    const auto& r = v["rft"];
    if (r.value("status", "") != "ok") {
      fmt::print("  RFT beside it: {} ({})\n", r.value("status", std::string("?")), r.value("reason", std::string("?")));
    } else {
      fmt::print("  RFT at this sinkage, pitch and speed: forward force {:+.4g} N, vertical {:.4g} N (weight {:.4g} N), "
                 "power {:.4g} W\n",
                 r["forward_force_N"].get<double>(), r["vertical_force_N"].get<double>(), r["weight_N"].get<double>(),
                 r["power_W"].get<double>());
      if (r.contains("free_velocity_m_s")) {
        fmt::print("    RFT free-running speed there {:.4g} m/s (slip {:.3g}), power {:.4g} W\n",
                   r["free_velocity_m_s"].get<double>(), r["free_slip"].get<double>(), r["free_power_W"].get<double>());
      } else {
        fmt::print("    {}\n", r.value("free_velocity_note", std::string()));
      }
    }
  }
}

}  // namespace helica::cli
