// Vehicle (MBD-DEM) parts of the DEM subcommands; see vehicle_cli.hpp.
#include <string>

#include <fmt/format.h>

#include "cli/vehicle_cli.hpp"
#include "mbd/vehicle_cosim.hpp"

namespace helica::cli {

std::optional<CraftSpec> read_vehicle_section(const ConfigDocument& doc, DemSetup& setup) {
  if (auto vt = doc.root().table("vehicle")) return read_craft(*vt, setup);
  return std::nullopt;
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

void print_vehicle_results(const VehicleResult* vehicle, const std::string& error) {
  if (!vehicle) {
    fmt::print("  vehicle: no summary ({})\n", error);
    return;
  }
  const VehicleResult& v = *vehicle;
  fmt::print("  vehicle ({}): velocity {:.4g} m/s, lateral {:.3g} m/s, sinkage {:.4g} m, pitch {:.3g} deg, "
             "total power {:.4g} W\n",
             v.steady ? (v.steady_at_fixed_tolerance ? "steady, noise-scaled tolerance" : "steady") : "NOT steady",
             v.velocity, v.lateral_velocity, v.sinkage, v.pitch_deg, v.total_power);
  if (v.slip) fmt::print("    no-slip velocity {:.4g} m/s, slip {:.4g}\n", *v.no_slip_velocity, *v.slip);
  for (const VehicleMotorResult& m : v.motors) {
    fmt::print("    {:<14} speed {:.4g} rad/s (set {:.4g}), torque {:.4g} N m, power {:.4g} W, sinkage {:.4g} m\n",
               m.body, m.speed, m.set_speed, m.torque, m.power, m.sinkage);
    if (m.saturated_s > 0) {
      const double fraction = m.saturated_fraction.value_or(0.0);
      fmt::print("      at max_motor_torque for {:.4g} s in all, {:.3g} % of the averaged span{}\n", m.saturated_s,
                 100 * fraction, fraction > 0 ? ": the speed was not held there" : "");
    }
  }
  fmt::print("    {}\n", v.note);
  if (v.rft) {
    const VehicleRft& r = *v.rft;
    if (r.status != "ok") {
      fmt::print("  RFT beside it: {} ({})\n", r.status, r.reason);
    } else {
      fmt::print("  RFT at this sinkage, pitch and speed: forward force {:+.4g} N, vertical {:.4g} N (weight {:.4g} N), "
                 "power {:.4g} W\n",
                 r.forward_force, r.vertical_force, r.weight, r.power);
      if (r.free_velocity) {
        fmt::print("    RFT free-running speed there {:.4g} m/s (slip {:.3g}), power {:.4g} W\n", *r.free_velocity,
                   *r.free_slip, *r.free_power);
      } else {
        fmt::print("    {}\n", r.free_velocity_note);
      }
    }
  }
}

}  // namespace helica::cli
