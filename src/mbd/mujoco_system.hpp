// A MuJoCo model and its data behind a small owning wrapper: load MJCF (or URDF) from a file or
// a string, step it in the split step1/step2 form the coupling needs, read poses, save state.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/types.hpp"
#include "dem/motion.hpp"

struct mjModel_;
struct mjData_;

namespace helica {

class MujocoSystem {
 public:
  // `name` is what error messages call the model (the file, or "generated vehicle").
  static MujocoSystem from_file(const std::string& path);
  static MujocoSystem from_xml(const std::string& xml, const std::string& name);
  MujocoSystem(MujocoSystem&&) noexcept;
  MujocoSystem& operator=(MujocoSystem&&) noexcept;
  ~MujocoSystem();

  const mjModel_* model() const { return model_; }
  mjData_* data() { return data_; }
  const mjData_* data() const { return data_; }
  const std::string& name() const { return name_; }

  void set_timestep(double dt);
  void set_gravity(const Vec3& g);
  // Ids by name; throw helica::Error naming the model when absent (or not a hinge).
  int body_id(const std::string& body) const;
  int hinge_dof(const std::string& joint) const;  // index into qvel / qfrc_applied
  int hinge_qpos(const std::string& joint) const;

  // Pose of the body frame and velocities of its origin (world frame); valid after
  // forward() or step1().
  BodyKinematics body_kinematics(int body) const;
  Vec3 body_com(int body) const;          // world centre of mass of the body alone
  Vec3 subtree_com(int body) const;       // of the body and everything it carries
  Vec3 com_velocity(int body) const;      // velocity of the body's own centre of mass
  double body_mass(int body) const;
  double subtree_mass(int body) const;
  double dof_inertia(int dof) const;      // diagonal of the joint-space inertia matrix

  // External loads for the next step2(): force and torque (world frame) about the body's COM.
  void set_body_wrench(int body, const Vec3& force, const Vec3& torque);
  void set_dof_force(int dof, double generalized_force);
  double dof_velocity(int dof) const;
  double time() const;

  void forward();  // all derived quantities for the current state
  // Output: copies the data into a separate view and derives poses, centres of mass and body
  // velocities there for the current qpos and qvel. The live data is left alone (recomputing
  // them in place between step1 and step2 changes step2's round-off, so a restart would not
  // reproduce a run that had written output at other times).
  void refresh_kinematics() const;
  // The same accessors on the output view (valid after refresh_kinematics()).
  BodyKinematics view_body_kinematics(int body) const;
  Vec3 view_subtree_com(int body) const;
  Vec3 view_com_velocity(int body) const;
  void step1();    // positions and velocities derived (mj_step1)
  void step2();    // forces, accelerations, integration (mj_step2)

  // The integration state (time, qpos, qvel, act, warm start, applied forces) as doubles,
  // enough to continue bit-identically; restore() refuses a vector of the wrong size.
  std::vector<double> save_state() const;
  void restore_state(const std::vector<double>& state);

 private:
  MujocoSystem(mjModel_* m, std::string name);
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
  mjData_* view_ = nullptr;  // output copy, see refresh_kinematics
  std::string name_;
};

}  // namespace helica
