// MBD-DEM coupling: free fall at each gravity preset, frames and centres of mass agreeing on
// both sides, the speed servo against the DEM torque, a wheel rolling on a rigid plane at
// omega R, a box coming to rest on a bed, bit-identical restart, and config errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <mujoco/mujoco.h>

#include "core/error.hpp"
#include "app/run_job.hpp"
#include "dem/world.hpp"
#include "io/config.hpp"
#include "io/csv.hpp"
#include "mbd/vehicle_cosim.hpp"
#include "mbd/vehicle_spec.hpp"
#include "tiny_craft_config.hpp"

namespace helica {
namespace {

namespace fs = std::filesystem;

std::string scratch_dir(const std::string& name) {
  const fs::path p = fs::path(HELICA_BINARY_DIR) / "test_scratch" / "mbd" / name;
  fs::create_directories(p);
  return p.string();
}

// A 5 cm x 4 cm box of 4 mm glass spheres filled to 2 cm (~700 grains), then `body_part`.
std::string bed_config(const std::string& gravity, const std::string& body_part, const std::string& out) {
  test::TinyBed bed;
  bed.gravity = gravity;
  bed.bed_file = out + "/../bed_" + gravity + ".ckpt";
  bed.output_dir = out;
  return test::tiny_bed_toml(bed) + body_part;
}

struct Loaded {
  DemSetup setup;
  CraftSpec vehicle;
};

Loaded load(const std::string& text, const std::string& dir = ".") {
  ConfigDocument doc = ConfigDocument::from_string(text, dir + "/vehicle.toml");
  Loaded l{read_dem_setup(doc), {}};
  l.vehicle = read_craft(*doc.root().table("vehicle"), l.setup);
  return l;
}

// Two screws on a chassis, turned 30 degrees about z, no grains needed.
const char* kTwinScrews = R"(
[[bodies]]
name = "left"
[bodies.screw]
pitch = 0.02
outer_radius = 0.008
length = 0.03
segments_per_turn = 24
[bodies.pose]
position = [0.02, 0.03, 0.05]
axis = [0.866, 0.5, 0]
roll_deg = 20
[[bodies]]
name = "right"
[bodies.screw]
pitch = 0.02
outer_radius = 0.008
length = 0.03
handedness = "left"
segments_per_turn = 24
[bodies.pose]
position = [0.03, 0.01, 0.05]
axis = [0.866, 0.5, 0]
[vehicle]
mass = 0.3
container_guard = false       # the screws overhang the tiny bed's walls; no grains here
[vehicle.chassis]
size = [0.05, 0.04, 0.01]
position = [0.025, 0.02, 0.06]
[vehicle.weight_box]
mass = 0.05
size = [0.02, 0.02, 0.01]
offset = [0.005, 0, 0.01]
[[vehicle.motors]]
body = "left"
rpm = 120
[[vehicle.motors]]
body = "right"
rpm = -120
)";

TEST(Vehicle, FreeCraftFallsAtEachGravityPreset) {
  for (const auto& [name, g] : std::vector<std::pair<std::string, double>>{
           {"earth", 9.81}, {"moon", 1.62}, {"mars", 3.71}, {"ceres", 0.27}}) {
    Loaded l = load(bed_config(name, kTwinScrews, scratch_dir("fall")));
    DemWorld world(l.setup.model);  // no grains: nothing touches the craft
    VehicleCoSimulator cosim(l.vehicle, l.setup);
    cosim.start(world, 0.0);
    const double h = l.setup.model.settings.time_step;
    const double z0 = cosim.system().subtree_com(mj_name2id(cosim.system().model(), mjOBJ_BODY, "chassis")).z();
    const int n = 2000;
    for (int i = 0; i < n; ++i) {
      cosim.before_step(world);
      world.step();
      cosim.after_step(world);
    }
    // Semi-implicit Euler: v_k = -g h k, z_n = z0 - g h^2 n (n + 1) / 2.
    std::vector<double> row;
    cosim.append_series(world, row);
    const double z = row[2];
    EXPECT_NEAR(z, z0 - g * h * h * n * (n + 1) / 2.0, 1e-12) << name;
    EXPECT_NEAR(row[7], -g * h * n, 1e-10) << name;  // vertical velocity
    // The DEM geometry moved with it (pose handed over at the last coupling, one step ago).
    const int body = mj_name2id(cosim.system().model(), mjOBJ_BODY, "left");
    const BodyKinematics mk = cosim.system().body_kinematics(body);
    const BodyKinematics dk = world.mesh_body_kinematics(0, world.state().time);
    EXPECT_LT((dk.position - mk.position).norm(), 2 * g * h * h * n + 1e-12) << name;
  }
}

TEST(Vehicle, FramesCentresOfMassAndServoAgreeBetweenSides) {
  Loaded l = load(bed_config("earth", kTwinScrews, scratch_dir("frames")));
  l.setup.model.settings.gravity = Vec3::Zero();
  DemWorld world(l.setup.model);
  VehicleCoSimulator cosim(l.vehicle, l.setup);
  cosim.start(world, 0.0);
  const MujocoSystem& sys = cosim.system();
  EXPECT_NEAR(sys.subtree_mass(mj_name2id(sys.model(), mjOBJ_BODY, "chassis")), 0.3, 1e-12);
  for (std::size_t i = 0; i < 2; ++i) {
    const MotorSpec& m = l.vehicle.motors[i];
    const MeshBodySpec& mb = l.setup.model.mesh_bodies[m.mesh_body];
    const int id = mj_name2id(sys.model(), mjOBJ_BODY, mb.name.c_str());
    EXPECT_LT((sys.body_com(id) - mb.initial_pose.to_world(m.mass.centre)).norm(), 1e-12);
    EXPECT_NEAR(sys.body_mass(id), m.mass.mass, 1e-12);
    // The joint axis is the screw axis (the pose's world axis).
    const Vec3 axis_world = sys.body_kinematics(id).orientation * m.axis_body;
    EXPECT_LT((axis_world - Vec3(0.866, 0.5, 0).normalized()).norm(), 1e-9);
  }
  const double tau = l.vehicle.servo_time_constant;
  const int n = static_cast<int>(std::ceil(20 * tau / l.setup.model.settings.time_step));
  for (int k = 0; k < n; ++k) {
    cosim.before_step(world);
    // After the hand-over the DEM geometry is where MuJoCo says, for every part.
    if (k % 500 == 0) {
      for (std::size_t i = 0; i < 2; ++i) {
        const int id = mj_name2id(sys.model(), mjOBJ_BODY, l.setup.model.mesh_bodies[i].name.c_str());
        const BodyKinematics mk = sys.body_kinematics(id);
        const BodyKinematics dk = world.mesh_body_kinematics(i, world.state().time);
        EXPECT_LT((mk.position - dk.position).norm(), 1e-15);
        EXPECT_LT((mk.orientation.coeffs() - dk.orientation.coeffs()).norm(), 1e-15);
        EXPECT_LT((mk.angular_velocity - dk.angular_velocity).norm(), 1e-15);
      }
    }
    world.step();
    cosim.after_step(world);
  }
  // Unloaded servo after 20 time constants: at the set speed to 1e-3.
  const double set = 120 * 2 * kPi / 60;
  EXPECT_NEAR(cosim.motor_speed(0), set, 1e-3 * set);
  EXPECT_NEAR(cosim.motor_speed(1), -set, 1e-3 * set);
}

// A plain wheel (2 cm, 1.5 cm wide, 50 g) on a 0.3 kg craft resting on the bed, at 60 rpm.
const std::string kWheelOnBed = test::tiny_wheel_craft_toml({});

std::vector<std::vector<double>> series(const std::string& dir, std::vector<std::string>* names = nullptr) {
  return read_time_series(dir + "/series.csv", names);
}

double column_mean(const std::vector<std::vector<double>>& rows, const std::vector<std::string>& names,
                   const std::string& name, double t0) {
  const auto c = static_cast<std::size_t>(std::find(names.begin(), names.end(), name) - names.begin());
  EXPECT_LT(c, names.size()) << name;
  double s = 0;
  int n = 0;
  for (const auto& r : rows) {
    if (r[0] >= t0) {
      s += r[c];
      ++n;
    }
  }
  return s / n;
}

// The wheel of kWheelOnBed on a fixed stand, 5 mm deep (a steady load), with `vehicle_keys`
// added to its [vehicle], run into `out` with options `o` (quiet).
struct StandRun {
  nlohmann::json summary;
  double time_step = 0;
  std::vector<double> saturated_s;  // VehicleCoSimulator::motor_saturated_seconds() at the end
};
StandRun run_wheel_stand(const std::string& out, const std::string& vehicle_keys, RunOptions o = {}) {
  std::string stand = kWheelOnBed;
  for (int i = 0; i < 2; ++i) stand.replace(stand.find("0.031]"), 6, "0.025]");
  stand.replace(stand.find("mass = 0.3"), 10, "mass = 0.3\nfixed = true" + vehicle_keys);
  Loaded l = load(bed_config("earth", stand, out));
  VehicleCoSimulator cosim(l.vehicle, l.setup);
  o.quiet = true;
  StandRun r;
  r.summary = run_summary_json(run_vehicle_job(l.setup, cosim, o));
  r.time_step = l.setup.time_step.time_step;
  r.saturated_s = cosim.motor_saturated_seconds();
  return r;
}

TEST(Vehicle, ServoHoldsSpeedUnderLoadAndBalancesTheDemTorque) {
  // On the fixed stand the load is steady, so averages mean something.
  const std::string out = scratch_dir("servo");
  const nlohmann::json summary = run_wheel_stand(out, "").summary;
  ASSERT_EQ(summary["status"], "completed");
  std::vector<std::string> names;
  const auto rows = series(out, &names);
  const double t0 = rows.back()[0] - 0.06;
  const double set = 60 * 2 * kPi / 60;
  EXPECT_NEAR(column_mean(rows, names, "wheel_speed_rad_s", t0), set, 0.02 * set);
  const double motor = column_mean(rows, names, "wheel_motor_torque_Nm", t0);
  const double dem = column_mean(rows, names, "wheel_axis_torque_Nm", t0);
  EXPECT_GT(std::abs(dem), 1e-6);  // the grains do resist
  // Over a window at constant speed the joint's inertia takes nothing: motor = -grains.
  EXPECT_NEAR(motor, -dem, 0.1 * std::abs(dem));
  const auto& v = summary["vehicle"];
  EXPECT_TRUE(v.contains("slip"));
  EXPECT_NEAR(v["no_slip_velocity_m_s"].get<double>(), 0.01 * v["motors"][0]["speed_rad_s"].get<double>(), 1e-12);
  // RFT beside the run is for screw crafts: a wheel gets the reason instead.
  EXPECT_EQ(v["rft"]["status"], "skipped");
  EXPECT_EQ(v["rft"]["reason"], "no motor turns a screw");
  // No torque limit: never saturated.
  EXPECT_EQ(v["motors"][0]["saturated_fraction"].get<double>(), 0.0);
  EXPECT_EQ(v["motors"][0]["saturated_s"].get<double>(), 0.0);
  EXPECT_EQ(v["motor_saturated_fraction"].get<double>(), 0.0);
  EXPECT_EQ(v["note"].get<std::string>().find("max_motor_torque"), std::string::npos);
}

TEST(Vehicle, MotorAtItsTorqueLimitIsReportedAsSaturated) {
  // The stand of the test above needs ~3e-6 N m; a third of that stalls the servo from the
  // first step (it starts at rest), so the whole drive is at the limit.
  const std::string limit = "\nmax_motor_torque = 1e-6";
  const StandRun run = run_wheel_stand(scratch_dir("servo_saturated"), limit);
  const nlohmann::json& summary = run.summary;
  ASSERT_EQ(summary["status"], "completed");
  const auto& m = summary["vehicle"]["motors"][0];
  EXPECT_EQ(m["saturated_fraction"].get<double>(), 1.0);
  EXPECT_EQ(summary["vehicle"]["motor_saturated_fraction"].get<double>(), 1.0);
  // Every servo update of the drive was at the limit: its whole duration but the first step
  // (whose torque the servo sets only after it).
  const double drive = summary["time"]["end_s"].get<double>() - summary["time"]["start_s"].get<double>();
  const double h = run.time_step;
  EXPECT_NEAR(m["saturated_s"].get<double>(), drive - h, 1e-6 * h);
  EXPECT_EQ(run.saturated_s[0], m["saturated_s"].get<double>());
  EXPECT_NEAR(m["torque_N_m"].get<double>(), 1e-6, 1e-18);
  EXPECT_LT(m["speed_rad_s"].get<double>(), 0.5 * m["set_speed_rad_s"].get<double>());  // not held
  EXPECT_NE(summary["vehicle"]["note"].get<std::string>().find("max_motor_torque"), std::string::npos);
  // The saturated time is in the checkpoint: stopped mid-way and restarted, the same.
  const std::string out_b = scratch_dir("servo_saturated_restart");
  double restarted = -1;
  for (int pass = 0; pass < 2; ++pass) {
    RunOptions ob;
    if (pass == 0) ob.stop_after = 0.061;
    ob.restart = pass == 1;
    const StandRun part = run_wheel_stand(out_b, limit, ob);
    const nlohmann::json& sb = part.summary;
    EXPECT_EQ(sb["status"], pass == 0 ? "stopped" : "completed");
    if (pass == 0) {
      EXPECT_LT(part.saturated_s[0], 0.5 * m["saturated_s"].get<double>());
    } else {
      restarted = sb["vehicle"]["motors"][0]["saturated_s"].get<double>();
    }
  }
  EXPECT_EQ(restarted, m["saturated_s"].get<double>());
}

// The example 2 cm ABS cube (STL) as a part fixed to the chassis, its centre at z.
std::string cube_part(double z) {
  const std::string cube = std::string(HELICA_SOURCE_DIR) + "/examples/geometry/cube_20mm.stl";
  return R"(
[[bodies]]
name = "box"
[bodies.mesh]
file = ")" + cube + R"("
scale = 0.001
origin = [0.01, 0.01, 0.01]
[bodies.pose]
position = [0.025, 0.02, )" + std::to_string(z) + R"(]
)";
}

// The cube alone on a 1 g chassis, its centre 2 cm above the bed's target surface.
std::string floating_cube_craft() {
  return cube_part(0.04) + R"(
[vehicle]
steady_window = 0.05
average_last = 0.05
[vehicle.chassis]
mass = 0.001
size = [0.01, 0.01, 0.01]
position = [0.025, 0.02, 0.04]
[[vehicle.parts]]
body = "box"
)";
}

TEST(Vehicle, RestartOfACoupledRunContinuesBitIdentically) {
  // A free craft (the cube as a float, a spinning wheel beside it) dropping onto the bed:
  // MuJoCo's free joint, the servo integral and loads averaged over a coupling interval of 3
  // steps all have to come back from the checkpoint.
  const std::string a = scratch_dir("restart_a"), b = scratch_dir("restart_b");
  const std::string craft = cube_part(0.031) + R"(
[[bodies]]
name = "wheel"
[bodies.wheel]
diameter = 0.02
width = 0.008
[bodies.pose]
position = [0.025, 0.034, 0.031]
[vehicle]
mass = 0.03
coupling_interval = 3
[vehicle.chassis]
size = [0.02, 0.02, 0.01]
position = [0.025, 0.025, 0.035]
[[vehicle.parts]]
body = "box"
[[vehicle.motors]]
body = "wheel"
rpm = 30
)";
  RunOptions o;
  o.quiet = true;
  o.duration_override = 0.08;
  {
    Loaded l = load(bed_config("earth", craft, a));
    VehicleCoSimulator cosim(l.vehicle, l.setup);
    run_summary_json(run_vehicle_job(l.setup, cosim, o));
  }
  {
    Loaded l = load(bed_config("earth", craft, b));
    VehicleCoSimulator cosim(l.vehicle, l.setup);
    RunOptions first = o;
    first.stop_after = 0.033;  // not a multiple of anything: mid-way between checkpoints
    run_summary_json(run_vehicle_job(l.setup, cosim, first));
  }
  {
    Loaded l = load(bed_config("earth", craft, b));
    VehicleCoSimulator cosim(l.vehicle, l.setup);
    RunOptions again = o;
    again.restart = true;
    run_summary_json(run_vehicle_job(l.setup, cosim, again));
  }
  std::vector<std::string> na, nb;
  const auto ra = series(a, &na), rb = series(b, &nb);
  ASSERT_EQ(na, nb);
  ASSERT_EQ(ra.size(), rb.size());
  for (std::size_t i = 0; i < ra.size(); ++i) {
    for (std::size_t c = 0; c < ra[i].size(); ++c) {
      ASSERT_EQ(ra[i][c], rb[i][c]) << "row " << i << " column " << na[c];
    }
  }
}

// The example 2 cm ABS cube (STL) fixed to a 1 g chassis, dropped from 1 cm above the bed.
TEST(Vehicle, DroppedBoxComesToRestWhereTheBedCarriesItsWeight) {
  const std::string out = scratch_dir("box");
  const std::string part = floating_cube_craft();
  Loaded l = load(bed_config("earth", part, out));
  VehicleCoSimulator cosim(l.vehicle, l.setup);
  RunOptions o;
  o.quiet = true;
  o.duration_override = 0.25;
  const nlohmann::json summary = run_summary_json(run_vehicle_job(l.setup, cosim, o));
  ASSERT_EQ(summary["status"], "completed");
  std::vector<std::string> names;
  const auto rows = series(out, &names);
  const double t0 = rows.back()[0] - 0.05;
  const double weight = l.vehicle.craft_mass() * 9.81;
  // At rest: no vertical speed, and the grains push up with the craft's weight.
  EXPECT_LT(std::abs(column_mean(rows, names, "vehicle_v_vertical_m_s", t0)), 2e-3);
  EXPECT_NEAR(column_mean(rows, names, "box_fz_N", t0), weight, 0.05 * weight);
  const double sink = column_mean(rows, names, "box_sinkage_m", t0);
  EXPECT_GT(sink, -0.004);  // resting on (or in) the surface, not hovering a grain above it
  EXPECT_LT(sink, 0.02);    // and not sunk through the 2 cm bed
}

// A four-wheel rover described in MJCF (the robotics user's format) on MuJoCo's rigid floor:
// no grains, so this checks the user-model path, the servos and the speed bookkeeping.
TEST(Vehicle, WheelsRollingOnARigidPlaneMoveAtOmegaR) {
  const std::string dir = scratch_dir("plane");
  const double r = 0.02;
  std::string xml = R"(<mujoco model="rover">
  <option timestep="1e-4"/>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1" friction="1 0.005 0.0001"/>
    <body name="chassis" pos="0 0 0.03">
      <freejoint/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="0.002 0.004 0.005"/>
)";
  std::string bodies;
  int k = 0;
  for (double x : {-0.05, 0.05}) {
    for (double y : {-0.04, 0.04}) {
      const std::string name = "w" + std::to_string(k++);
      xml += "      <body name=\"" + name + "\" pos=\"" + std::to_string(x) + " " + std::to_string(y) + " -0.01\">\n";
      xml += "        <joint name=\"" + name + "_motor\" type=\"hinge\" axis=\"0 1 0\"/>\n";
      xml += "        <inertial pos=\"0 0 0\" mass=\"0.05\" diaginertia=\"1e-5 1e-5 1e-5\"/>\n";
      xml += "        <geom type=\"cylinder\" size=\"0.02 0.005\" zaxis=\"0 1 0\" mass=\"0\"/>\n      </body>\n";
      bodies += "[[bodies]]\nname = \"" + name + "\"\n[bodies.wheel]\ndiameter = 0.04\nwidth = 0.01\n[bodies.pose]\n";
      bodies += "position = [" + std::to_string(x) + ", " + std::to_string(y) + ", 0.02]\n";
    }
  }
  xml += "    </body>\n  </worldbody>\n</mujoco>\n";
  {
    std::ofstream f(dir + "/rover.xml");
    f << xml;
  }
  // The wheels roll on MuJoCo's plane, beside the DEM box: the container does not concern them.
  std::string vehicle = bodies + "[vehicle]\nmjcf = \"" + dir + "/rover.xml\"\nservo_time_constant = 0.01\n" +
                        "container_guard = false\n";
  for (int i = 0; i < 4; ++i) vehicle += "[[vehicle.motors]]\nbody = \"w" + std::to_string(i) + "\"\nrpm = 60\n";
  Loaded l = load(bed_config("earth", vehicle, dir));
  DemWorld world(l.setup.model);
  VehicleCoSimulator cosim(l.vehicle, l.setup);
  cosim.start(world, 0.0);
  const double h = l.setup.model.settings.time_step;
  const int n = static_cast<int>(0.4 / h);
  double v_sum = 0, w_sum = 0;
  int samples = 0;
  for (int i = 0; i < n; ++i) {
    cosim.before_step(world);
    world.step();
    cosim.after_step(world);
    if (i > n / 2 && i % 50 == 0) {
      std::vector<double> row;
      cosim.append_series(world, row);
      v_sum += row[5];  // vehicle_v_forward_m_s
      w_sum += cosim.motor_speed(0);
      ++samples;
    }
  }
  // Positive spin about +y moves the contact point towards -x, so the craft goes +x at omega R.
  const double omega = w_sum / samples, v = v_sum / samples;
  EXPECT_NEAR(omega, 2 * kPi, 0.01 * 2 * kPi);
  EXPECT_NEAR(v, omega * r, 0.01 * omega * r);
}

// A one-screw craft inside the tiny box, no grains: it falls freely until the screw's lowest
// vertex passes the floor, and the run stops there, naming the part, the wall and the time.
// A one-screw craft (2 cm pitch, 8 mm radius, 3 cm long, axis along x, 0.2 kg) with the screw and
// chassis centres where given and `vehicle_keys` added to [vehicle]: no grains needed.
std::string one_screw_craft(const std::string& screw_at, const std::string& chassis_at,
                            const std::string& vehicle_keys = "") {
  return R"(
[[bodies]]
name = "screw"
[bodies.screw]
pitch = 0.02
outer_radius = 0.008
length = 0.03
segments_per_turn = 24
[bodies.pose]
position = [)" + screw_at + R"(]
axis = [1, 0, 0]
[vehicle]
mass = 0.2
)" + vehicle_keys + R"([vehicle.chassis]
size = [0.03, 0.02, 0.01]
position = [)" + chassis_at + R"(]
[[vehicle.motors]]
body = "screw"
rpm = 30
)";
}

TEST(Vehicle, APartReachingPastTheContainerFloorStopsTheRun) {
  const std::string craft = one_screw_craft("0.025, 0.02, 0.012", "0.025, 0.02, 0.03");
  for (const bool guard : {true, false}) {
    std::string text = craft;
    if (!guard) text.replace(text.find("mass = 0.2"), 10, "mass = 0.2\ncontainer_guard = false");
    Loaded l = load(bed_config("earth", text, scratch_dir("guard")));
    DemWorld world(l.setup.model);
    VehicleCoSimulator cosim(l.vehicle, l.setup);
    cosim.start(world, 0.0);
    double lowest = 1e300;
    for (const Vec3& v : l.setup.model.mesh_bodies[0].mesh->vertices) {
      lowest = std::min(lowest, l.setup.model.mesh_bodies[0].initial_pose.to_world(v).z());
    }
    ASSERT_GT(lowest, 0.003);
    // Semi-implicit Euler from rest: the craft has fallen g h^2 k (k + 1) / 2 after k steps,
    // and the guard looks at the pose handed over before each step.
    const double g = 9.81, h = l.setup.model.settings.time_step;
    const int expected = static_cast<int>(std::ceil((-1 + std::sqrt(1 + 8 * lowest / (g * h * h))) / 2));
    int stopped_at = -1;
    std::string message;
    for (int k = 0; k < expected + 50; ++k) {
      try {
        cosim.before_step(world);
      } catch (const SimulationError& e) {
        stopped_at = k;
        message = e.what();
        break;
      }
      world.step();
      cosim.after_step(world);
    }
    if (!guard) {
      EXPECT_EQ(stopped_at, -1) << message;
      continue;
    }
    ASSERT_GE(stopped_at, 0) << "the screw passed the floor unnoticed";
    EXPECT_NEAR(stopped_at, expected, 2) << message;
    EXPECT_NE(message.find("'screw'"), std::string::npos) << message;
    EXPECT_NE(message.find("box_z_min"), std::string::npos) << message;
    EXPECT_NE(message.find("fill_height"), std::string::npos) << message;
  }
  // A craft that starts across a wall is a configuration error, found before any step.
  std::string across = craft;
  across.replace(across.find("position = [0.025, 0.02, 0.012]"), 31, "position = [0.045, 0.02, 0.012]");
  Loaded l = load(bed_config("earth", across, scratch_dir("guard")));
  DemWorld world(l.setup.model);
  VehicleCoSimulator cosim(l.vehicle, l.setup);
  try {
    cosim.start(world, 0.0);
    ADD_FAILURE() << "a screw across the box's x_max wall was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("starts"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("box_x_max"), std::string::npos) << e.what();
  }
}

// end_of_bed_margin: a part coming within the margin of the wall ahead ends the run, complete.
// No grains, gravity tilted 22 degrees toward -x: the screw (its axis along x, so its turning
// does not move its x extent) falls backwards (the craft's forward is +x) toward the box's x_min
// wall while it falls to the floor. The reason comes at the step at which free fall has taken the
// craft the margin (the direction counts from then on) and its lowest-x vertex within the margin
// of x_min. Started 3.5 mm from x_max with a 5 mm margin, it ends at x_min, 1.2 cm away: the wall
// behind its travel does not count.
TEST(Vehicle, EndOfBedMarginEndsTheRunAtTheWallAhead) {
  const std::string craft =
      one_screw_craft("0.0185, 0.02, 0.1", "0.025, 0.02, 0.12", "end_of_bed_margin = 0.002\n");
  struct Case {
    std::string margin, x;  // config values
    double m;
  };
  for (const Case& c : {Case{"0.002", "0.0185", 0.002}, Case{"0", "0.0185", 0.0}, Case{"0.005", "0.0315", 0.005}}) {
    SCOPED_TRACE(c.margin + " at x " + c.x);
    std::string text = craft;
    text.replace(text.find("end_of_bed_margin = 0.002"), 25, "end_of_bed_margin = " + c.margin);
    text.replace(text.find("position = [0.0185,"), 19, "position = [" + c.x + ",");
    text = bed_config("earth", text, scratch_dir("end_of_bed"));
    text.replace(text.find("gravity = \"earth\""), 17, "gravity = [-4.0, 0.0, -9.81]");
    Loaded l = load(text);
    DemWorld world(l.setup.model);
    VehicleCoSimulator cosim(l.vehicle, l.setup);
    cosim.start(world, 0.0);
    double gap = 1e300, behind = 1e300;
    for (const Vec3& v : l.setup.model.mesh_bodies[0].mesh->vertices) {
      const double x = l.setup.model.mesh_bodies[0].initial_pose.to_world(v).x();
      gap = std::min(gap, x);
      behind = std::min(behind, 0.05 - x);
    }
    if (c.m == 0.005) {
      ASSERT_LT(behind, c.m);  // x_max within the margin from the start
    } else {
      ASSERT_NEAR(gap, 0.0035, 0.0005);
    }
    // Semi-implicit Euler from rest: after k + 1 multibody steps the craft has moved
    // a h^2 (k + 1)(k + 2) / 2 toward x_min; the floor is farther (9 cm at g).
    const double a = 4.0, h = l.setup.model.settings.time_step;
    const double travel = std::max(c.m, gap - c.m);
    const double n = (-1 + std::sqrt(1 + 8 * travel / (a * h * h))) / 2;  // steps k + 1
    const int expected = static_cast<int>(std::ceil(n)) - 1;
    int ended_at = -1;
    std::string reason;
    // Off: up to a few steps before the screw would reach the wall (the guard's error).
    const int last = c.m == 0 ? expected - 3 : expected + 50;
    for (int k = 0; k < last && ended_at < 0; ++k) {
      cosim.before_step(world);
      world.step();
      cosim.after_step(world);
      reason = cosim.end_reason(world);
      if (!reason.empty()) ended_at = k;
    }
    if (c.m == 0) {
      EXPECT_EQ(ended_at, -1) << reason;
      continue;
    }
    ASSERT_GE(ended_at, 0) << "the screw passed the margin unnoticed";
    EXPECT_NEAR(ended_at, expected, 2) << reason;
    EXPECT_NE(reason.find("'screw'"), std::string::npos) << reason;
    EXPECT_NE(reason.find("box_x_min"), std::string::npos) << reason;
    EXPECT_NE(reason.find("end of the bed"), std::string::npos) << reason;
  }
  // The margin measures against the walls the guard watches: without the guard it is refused.
  std::string unguarded = craft;
  unguarded.replace(unguarded.find("mass = 0.2"), 10, "mass = 0.2\ncontainer_guard = false");
  try {
    load(bed_config("earth", unguarded, scratch_dir("end_of_bed")));
    ADD_FAILURE() << "end_of_bed_margin without the container guard was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("end_of_bed_margin"), std::string::npos) << e.what();
  }
}

// The runner ends a run whose craft reaches the margin as complete: status completed, the reason
// in summary.json, the last row at the end, the vehicle summary over the drive so far; a restart
// adds no step. The screw craft of the test above, in the tilted gravity, 7 cm above the tiny bed
// (settled in that gravity): it ends at the x_min wall in free fall, 32 ms in.
TEST(Vehicle, RunEndedAtTheEndOfTheBedIsCompleteAndStaysEnded) {
  const std::string out = scratch_dir("end_of_bed_run");
  const std::string craft = one_screw_craft("0.0185, 0.02, 0.1", "0.025, 0.02, 0.12",
                                             "end_of_bed_margin = 0.002\nsteady_window = 0.005\naverage_last = 0.01\n");
  std::string text = bed_config("earth", craft, out);
  text.replace(text.find("gravity = \"earth\""), 17, "gravity = [-4.0, 0.0, -9.81]");
  text.replace(text.find("bed_earth.ckpt"), 14, "bed_tilted.ckpt");
  Loaded l = load(text);
  RunOptions o;
  o.quiet = true;
  o.duration_override = 0.1;
  nlohmann::json summary;
  {
    VehicleCoSimulator cosim(l.vehicle, l.setup);
    summary = run_summary_json(run_vehicle_job(l.setup, cosim, o));
  }
  ASSERT_EQ(summary["status"], "completed");
  ASSERT_TRUE(summary.contains("end_reason")) << summary.dump();
  const std::string reason = summary["end_reason"];
  EXPECT_NE(reason.find("'screw'"), std::string::npos) << reason;
  EXPECT_NE(reason.find("box_x_min"), std::string::npos) << reason;
  EXPECT_NE(reason.find("end of the bed"), std::string::npos) << reason;
  const double start = summary["time"]["start_s"].get<double>(), end = summary["time"]["end_s"].get<double>();
  // Free fall at 4 m/s^2 along -x over the 2 mm margin (the screw starts 3.5 mm from the wall,
  // and the direction counts after a margin's travel): 31.6 ms.
  EXPECT_NEAR(end - start, std::sqrt(2 * 0.002 / 4.0), 0.003);
  EXPECT_LT(end, summary["time"]["target_end_s"].get<double>() - 0.05);
  ASSERT_TRUE(summary["vehicle"].contains("velocity_m_s")) << summary["vehicle"].dump();
  const auto rows = series(out);
  EXPECT_NEAR(rows.back()[0], end, 1e-12);  // the record stops where the run ended
  RunOptions again = o;
  again.restart = true;
  VehicleCoSimulator cosim(l.vehicle, l.setup);
  const nlohmann::json resumed = run_summary_json(run_vehicle_job(l.setup, cosim, again));
  EXPECT_EQ(resumed["status"], "completed");
  EXPECT_EQ(resumed["time"]["steps"], 0);
  EXPECT_EQ(resumed["time"]["end_s"].get<double>(), end);
  EXPECT_EQ(resumed.value("end_reason", std::string()), reason);
}

TEST(Vehicle, RepeatedRunsInOneProcessAreIdentical) {
  // Determinism across runs sharing a process (a study runs many): nothing leaks between them.
  const std::string a = scratch_dir("rep_a"), b = scratch_dir("rep_b");
  const std::string craft = cube_part(0.031) + R"(
[[bodies]]
name = "wheel"
[bodies.wheel]
diameter = 0.02
width = 0.008
[bodies.pose]
position = [0.025, 0.034, 0.031]
[vehicle]
mass = 0.03
coupling_interval = 3
[vehicle.chassis]
size = [0.02, 0.02, 0.01]
position = [0.025, 0.025, 0.035]
[[vehicle.parts]]
body = "box"
[[vehicle.motors]]
body = "wheel"
rpm = 30
)";
  RunOptions o;
  o.quiet = true;
  o.duration_override = 0.08;
  for (const auto& d : {a, b}) {
    Loaded l = load(bed_config("earth", craft, d));
    VehicleCoSimulator cosim(l.vehicle, l.setup);
    run_summary_json(run_vehicle_job(l.setup, cosim, o));
  }
  std::vector<std::string> na, nb;
  const auto ra = series(a, &na), rb = series(b, &nb);
  for (std::size_t i = 0; i < ra.size(); ++i) {
    for (std::size_t c = 0; c < ra[i].size(); ++c) {
      ASSERT_EQ(ra[i][c], rb[i][c]) << "row " << i << " column " << na[c];
    }
  }
}

// The active region is a convergence parameter: freezing grains beyond d of the body must not
// change the answer, checked by doubling d (and against no freezing at all). d = 5 mm (1.25
// grains) is too small and fails this check (sinkage 1.5 instead of 2.2 mm); 10 mm passes.
TEST(Vehicle, ActiveRegionDoublingCheckTellsAConvergedRegionFromATooSmallOne) {
  // The cube resting on the bed with regions of 10 and 20 mm (2.5 and 5 grain sizes) and with
  // none. On this 5 x 4 cm bed a 40 mm region would freeze nothing, so the run with none is the
  // 20 mm region's doubling. Measured (seven runs: skins 0.1-0.3 d, the rest rule judged at full
  // or at every rebuild, the region made again every 5 steps): unfrozen 2.348 mm; 20 mm 2.331-2.357 mm; 10 mm 1.59-1.86
  // mm, 20-30 % low in every one. The doubling check must tell the two apart.
  const std::string part = floating_cube_craft();
  struct Result {
    double sink, fz;
    long long frozen;
  };
  auto run_with = [&](double distance) {
    const std::string out = scratch_dir("active_" + std::to_string(distance));
    std::string text = bed_config("earth", part, out);
    text.replace(text.find("threads = 1"), 11, "threads = 1\nactive_distance = " + std::to_string(distance));
    Loaded l = load(text);
    VehicleCoSimulator cosim(l.vehicle, l.setup);
    RunOptions o;
    o.quiet = true;
    o.duration_override = 0.25;
    const nlohmann::json summary = run_summary_json(run_vehicle_job(l.setup, cosim, o));
    std::vector<std::string> names;
    const auto rows = series(out, &names);
    const double t0 = rows.back()[0] - 0.05;
    return Result{column_mean(rows, names, "box_sinkage_m", t0), column_mean(rows, names, "box_fz_N", t0),
                  summary["results"]["frozen_grains"].get<long long>()};
  };
  const Result all = run_with(0.0), d = run_with(0.01), d2 = run_with(0.02);
  std::printf("active distance 0 / 10 / 20 mm: sinkage %.4g / %.4g / %.4g mm, load %.5g / %.5g / %.5g N, frozen %lld / "
              "%lld / %lld\n", 1e3 * all.sink, 1e3 * d.sink, 1e3 * d2.sink, all.fz, d.fz, d2.fz, all.frozen, d.frozen,
              d2.frozen);
  EXPECT_EQ(all.frozen, 0);
  EXPECT_GT(d.frozen, d2.frozen);  // a smaller region freezes more grains
  EXPECT_GT(d2.frozen, 0);
  // 20 mm, doubled (nothing frozen): the same sinkage within 0.1 mm (5x the largest change seen).
  EXPECT_NEAR(d2.sink, all.sink, 1e-4);
  // 10 mm, doubled to 20: a change of more than 0.2 mm (the smallest seen 0.47): not converged.
  EXPECT_GT(d2.sink - d.sink, 2e-4);
  // The grains carry the cube's weight whatever the region (static balance, 5 %).
  EXPECT_NEAR(d.fz, d2.fz, 0.05 * d2.fz);
  EXPECT_NEAR(d2.fz, all.fz, 0.05 * all.fz);
}

TEST(Vehicle, BadVehicleConfigsAreRefusedWithTheKey) {
  const std::string dir = scratch_dir("bad");
  auto error_of = [&](const std::string& text) {
    try {
      load(bed_config("earth", text, dir));
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string t = kTwinScrews;
  std::string negative = bed_config("earth", t, dir);
  negative.replace(negative.find("threads = 1"), 11, "threads = 1\nactive_distance = -0.01");
  try {
    load(negative);
    ADD_FAILURE() << "a negative active_distance was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("active_distance"), std::string::npos) << e.what();
  }
  std::string slow = bed_config("earth", t, dir);
  slow.replace(slow.find("threads = 1"), 11, "threads = 1\nactive_rest_speed = -1");
  try {
    load(slow);
    ADD_FAILURE() << "a negative active_rest_speed was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("active_rest_speed"), std::string::npos) << e.what();
  }
  EXPECT_NE(error_of(t + "coupling_intervall = 2\n").find("coupling_intervall"), std::string::npos);
  std::string missing = kWheelOnBed;
  missing.replace(missing.find("body = \"wheel\""), 14, "body = \"whel\"");
  EXPECT_NE(error_of(missing).find("no [[bodies]] entry is named 'whel'"), std::string::npos);
  std::string light = kWheelOnBed;
  light.replace(light.find("mass = 0.3"), 10, "mass = 0.01");
  EXPECT_NE(error_of(light).find("does not exceed its parts"), std::string::npos);
  std::string moving = kWheelOnBed;
  moving.replace(moving.find("[vehicle]"), 9, "[bodies.motion]\nrpm = 10\n[vehicle]");
  EXPECT_NE(error_of(moving).find("prescribed [bodies.motion]"), std::string::npos);
  // The noise-scaled steady tolerance: the cap alone means nothing, and it may not undercut
  // the fixed tolerance.
  auto with_vehicle_keys = [&](const std::string& keys) {
    std::string c = kTwinScrews;
    c.replace(c.find("[vehicle]\n"), 10, "[vehicle]\n" + keys);
    return c;
  };
  const std::string cap_alone = error_of(with_vehicle_keys("steady_max_tolerance = 0.1\n"));
  EXPECT_NE(cap_alone.find("steady_max_tolerance"), std::string::npos) << cap_alone;
  EXPECT_NE(cap_alone.find("steady_noise_sigmas"), std::string::npos) << cap_alone;
  const std::string low_cap =
      error_of(with_vehicle_keys("steady_noise_sigmas = 2\nsteady_max_tolerance = 0.005\n"));
  EXPECT_NE(low_cap.find("below steady_tolerance"), std::string::npos) << low_cap;
  // The end-of-bed margin is a distance: negative or absurd values are refused by name.
  for (const char* margin : {"end_of_bed_margin = -0.01\n", "end_of_bed_margin = 20.0\n"}) {
    const std::string bad_margin = error_of(with_vehicle_keys(margin));
    EXPECT_NE(bad_margin.find("end_of_bed_margin"), std::string::npos) << margin << bad_margin;
  }
  const Loaded scaled = load(bed_config("earth", with_vehicle_keys("steady_noise_sigmas = 2\n"), dir));
  EXPECT_EQ(scaled.vehicle.steady.noise_sigmas, 2.0);
  EXPECT_EQ(scaled.vehicle.steady.max_tolerance, 0.05);
  EXPECT_EQ(load(bed_config("earth", t, dir)).vehicle.steady.noise_sigmas, 0.0);  // off by default
}

}  // namespace
}  // namespace helica
