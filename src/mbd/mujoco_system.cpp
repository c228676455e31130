#include "mbd/mujoco_system.hpp"

#include <cstring>

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "core/error.hpp"

namespace helica {

MujocoSystem::MujocoSystem(mjModel* m, std::string name)
    : model_(m), data_(mj_makeData(m)), view_(mj_makeData(m)), name_(std::move(name)) {
  if (!data_ || !view_) {
    if (data_) mj_deleteData(data_);
    if (view_) mj_deleteData(view_);
    mj_deleteModel(model_);
    throw Error(fmt::format("{}: MuJoCo could not allocate its data", name_));
  }
}

namespace {

// MuJoCo reports a fatal error by calling mju_user_error, and by default exits the process (an
// empty model text did): Helica turns it into an error naming the model, as any bad input.
[[noreturn]] void throw_mujoco_error(const char* message) { throw Error(fmt::format("MuJoCo: {}", message)); }

void route_mujoco_errors() {
  static const bool routed = [] {
    mju_user_error = throw_mujoco_error;
    return true;
  }();
  (void)routed;
}

}  // namespace

MujocoSystem MujocoSystem::from_file(const std::string& path) {
  route_mujoco_errors();
  char error[1024] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
  if (!m) throw Error(fmt::format("{}: MuJoCo cannot load this model: {}", path, error));
  return MujocoSystem(m, path);
}

MujocoSystem MujocoSystem::from_xml(const std::string& xml, const std::string& name) {
  route_mujoco_errors();
  if (xml.find_first_not_of(" \t\r\n") == std::string::npos) throw Error(fmt::format("{}: the model text is empty", name));
  // MuJoCo 2.2 loads from memory through a virtual file system.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* file = "helica_vehicle.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), file, static_cast<int>(xml.size())) != 0) {
    throw Error(fmt::format("{}: MuJoCo virtual file system refused the model text", name));
  }
  std::memcpy(vfs->filedata[vfs->nfile - 1], xml.data(), xml.size());
  char error[1024] = "";
  mjModel* m = mj_loadXML(file, vfs.get(), error, sizeof(error));
  mj_deleteVFS(vfs.get());
  if (!m) throw Error(fmt::format("{}: MuJoCo rejected the model: {}", name, error));
  return MujocoSystem(m, name);
}

MujocoSystem::MujocoSystem(MujocoSystem&& o) noexcept
    : model_(o.model_), data_(o.data_), view_(o.view_), name_(std::move(o.name_)) {
  o.model_ = nullptr;
  o.data_ = nullptr;
  o.view_ = nullptr;
}

MujocoSystem& MujocoSystem::operator=(MujocoSystem&& o) noexcept {
  if (this != &o) {
    if (view_) mj_deleteData(view_);
    if (data_) mj_deleteData(data_);
    if (model_) mj_deleteModel(model_);
    model_ = o.model_;
    data_ = o.data_;
    view_ = o.view_;
    name_ = std::move(o.name_);
    o.model_ = nullptr;
    o.data_ = nullptr;
    o.view_ = nullptr;
  }
  return *this;
}

MujocoSystem::~MujocoSystem() {
  if (view_) mj_deleteData(view_);
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
}

void MujocoSystem::set_timestep(double dt) { model_->opt.timestep = dt; }
void MujocoSystem::set_gravity(const Vec3& g) {
  for (int i = 0; i < 3; ++i) model_->opt.gravity[i] = g[i];
}

int MujocoSystem::body_id(const std::string& body) const {
  const int id = mj_name2id(model_, mjOBJ_BODY, body.c_str());
  if (id < 0) throw Error(fmt::format("{}: the multibody model has no body named '{}'", name_, body));
  return id;
}

namespace {
int hinge_joint(const mjModel* m, const std::string& model_name, const std::string& joint) {
  const int id = mj_name2id(m, mjOBJ_JOINT, joint.c_str());
  if (id < 0) throw Error(fmt::format("{}: the multibody model has no joint named '{}'", model_name, joint));
  if (m->jnt_type[id] != mjJNT_HINGE) {
    throw Error(fmt::format("{}: joint '{}' is not a hinge (a motor needs a revolute joint)", model_name, joint));
  }
  return id;
}
}  // namespace

int MujocoSystem::hinge_dof(const std::string& joint) const { return model_->jnt_dofadr[hinge_joint(model_, name_, joint)]; }
int MujocoSystem::hinge_qpos(const std::string& joint) const { return model_->jnt_qposadr[hinge_joint(model_, name_, joint)]; }



Vec3 MujocoSystem::body_com(int body) const {
  const mjtNum* c = data_->xipos + 3 * body;
  return Vec3(c[0], c[1], c[2]);
}

Vec3 MujocoSystem::subtree_com(int body) const {
  const mjtNum* c = data_->subtree_com + 3 * body;
  return Vec3(c[0], c[1], c[2]);
}

Vec3 MujocoSystem::com_velocity(int body) const {
  mjtNum vel[6];
  mj_objectVelocity(model_, data_, mjOBJ_BODY, body, vel, 0);
  return Vec3(vel[3], vel[4], vel[5]);
}

double MujocoSystem::body_mass(int body) const { return model_->body_mass[body]; }
double MujocoSystem::subtree_mass(int body) const { return model_->body_subtreemass[body]; }
double MujocoSystem::dof_inertia(int dof) const { return data_->qM[model_->dof_Madr[dof]]; }

void MujocoSystem::set_body_wrench(int body, const Vec3& force, const Vec3& torque) {
  mjtNum* w = data_->xfrc_applied + 6 * body;
  for (int i = 0; i < 3; ++i) {
    w[i] = force[i];
    w[3 + i] = torque[i];
  }
}

void MujocoSystem::set_dof_force(int dof, double f) { data_->qfrc_applied[dof] = f; }
double MujocoSystem::dof_velocity(int dof) const { return data_->qvel[dof]; }
double MujocoSystem::time() const { return data_->time; }

void MujocoSystem::forward() { mj_forward(model_, data_); }
void MujocoSystem::refresh_kinematics() const {
  mj_copyData(view_, model_, data_);
  mj_kinematics(model_, view_);
  mj_comPos(model_, view_);
  mj_comVel(model_, view_);
}

namespace {
BodyKinematics kinematics_of(const mjModel* m, const mjData* d, int body) {
  BodyKinematics k;
  const mjtNum* p = d->xpos + 3 * body;
  const mjtNum* q = d->xquat + 4 * body;
  k.position = Vec3(p[0], p[1], p[2]);
  k.orientation = Quat(q[0], q[1], q[2], q[3]).normalized();
  mjtNum vel[6];
  mj_objectVelocity(m, d, mjOBJ_XBODY, body, vel, 0);  // [rot; lin] at xpos, world axes
  k.angular_velocity = Vec3(vel[0], vel[1], vel[2]);
  k.velocity = Vec3(vel[3], vel[4], vel[5]);
  return k;
}
}  // namespace

BodyKinematics MujocoSystem::body_kinematics(int body) const { return kinematics_of(model_, data_, body); }
BodyKinematics MujocoSystem::view_body_kinematics(int body) const { return kinematics_of(model_, view_, body); }
Vec3 MujocoSystem::view_subtree_com(int body) const {
  const mjtNum* c = view_->subtree_com + 3 * body;
  return Vec3(c[0], c[1], c[2]);
}
Vec3 MujocoSystem::view_com_velocity(int body) const {
  mjtNum vel[6];
  mj_objectVelocity(model_, view_, mjOBJ_BODY, body, vel, 0);
  return Vec3(vel[3], vel[4], vel[5]);
}
void MujocoSystem::step1() { mj_step1(model_, data_); }
void MujocoSystem::step2() { mj_step2(model_, data_); }

std::vector<double> MujocoSystem::save_state() const {
  std::vector<double> s;
  s.push_back(data_->time);
  s.insert(s.end(), data_->qpos, data_->qpos + model_->nq);
  s.insert(s.end(), data_->qvel, data_->qvel + model_->nv);
  s.insert(s.end(), data_->act, data_->act + model_->na);
  s.insert(s.end(), data_->qacc_warmstart, data_->qacc_warmstart + model_->nv);
  s.insert(s.end(), data_->ctrl, data_->ctrl + model_->nu);
  s.insert(s.end(), data_->qfrc_applied, data_->qfrc_applied + model_->nv);
  s.insert(s.end(), data_->xfrc_applied, data_->xfrc_applied + 6 * model_->nbody);
  return s;
}

void MujocoSystem::restore_state(const std::vector<double>& s) {
  const std::size_t need = 1 + model_->nq + 3 * static_cast<std::size_t>(model_->nv) + model_->na + model_->nu +
                           6 * static_cast<std::size_t>(model_->nbody);
  if (s.size() != need) {
    throw Error(fmt::format("{}: saved multibody state has {} values, this model needs {} (was the vehicle changed?)",
                            name_, s.size(), need));
  }
  const double* p = s.data();
  data_->time = *p++;
  auto copy = [&p](mjtNum* dst, int n) {
    std::memcpy(dst, p, sizeof(double) * static_cast<std::size_t>(n));
    p += n;
  };
  copy(data_->qpos, model_->nq);
  copy(data_->qvel, model_->nv);
  copy(data_->act, model_->na);
  copy(data_->qacc_warmstart, model_->nv);
  copy(data_->ctrl, model_->nu);
  copy(data_->qfrc_applied, model_->nv);
  copy(data_->xfrc_applied, 6 * model_->nbody);
}

}  // namespace helica
