#include "dem/body_loads.hpp"

#include <fmt/format.h>

#include <cmath>

#include "core/error.hpp"

namespace helica {

BodyLoadAccumulator::BodyLoadAccumulator(const SliceSpec& slices) : spec_(slices) {
  if (spec_.count > 0) {
    if (!(spec_.axis_body.norm() > 1e-12) || !spec_.axis_body.allFinite()) {
      throw Error("body loads: the slice axis must be a non-zero finite direction");
    }
    if (!std::isfinite(spec_.axial_min) || !std::isfinite(spec_.axial_max) ||
        !(spec_.axial_max > spec_.axial_min)) {
      throw Error(fmt::format("body loads: the slice range [{}, {}] m must be finite and non-empty",
                              spec_.axial_min, spec_.axial_max));
    }
    spec_.axis_body.normalize();
  }
  slice_force_.assign(spec_.count, Vec3::Zero());
}

void BodyLoadAccumulator::reset(const Pose& body_pose) {
  pose_ = body_pose;
  count_ = 0;
  force_.setZero();
  moment_.setZero();
  rolling_.setZero();
  for (Vec3& f : slice_force_) f.setZero();
  outside_force_.setZero();
}

void BodyLoadAccumulator::append_sums(std::vector<double>& out) const {
  out.push_back(static_cast<double>(count_));  // exact below 2^53 contacts
  for (const Vec3* v : {&force_, &moment_, &rolling_, &outside_force_}) out.insert(out.end(), v->data(), v->data() + 3);
  for (const Vec3& f : slice_force_) out.insert(out.end(), f.data(), f.data() + 3);
}

void BodyLoadAccumulator::add_sums(const std::vector<double>& in, std::size_t& at) {
  const std::size_t n = 13 + 3 * slice_force_.size();
  if (at + n > in.size()) throw Error("body loads: a record of sums is cut short");
  count_ += static_cast<std::size_t>(in[at]);
  std::size_t k = at + 1;
  for (Vec3* v : {&force_, &moment_, &rolling_, &outside_force_}) {
    *v += Vec3(in[k], in[k + 1], in[k + 2]);
    k += 3;
  }
  for (Vec3& f : slice_force_) {
    f += Vec3(in[k], in[k + 1], in[k + 2]);
    k += 3;
  }
  at = k;
}

long BodyLoadAccumulator::slice_of(const Vec3& body_point) const {
  if (spec_.count == 0) return -1;
  const double s = spec_.axis_body.dot(body_point);
  if (!(s >= spec_.axial_min && s <= spec_.axial_max)) return -1;
  const double w = (spec_.axial_max - spec_.axial_min) / static_cast<double>(spec_.count);
  const long i = static_cast<long>(std::floor((s - spec_.axial_min) / w));
  return std::min(i, static_cast<long>(spec_.count) - 1);
}

void BodyLoadAccumulator::add(const ContactLoad& c) {
  ++count_;
  force_ += c.force_world;
  moment_ += (c.point_world - pose_.position).cross(c.force_world);
  rolling_ += c.rolling_torque_world;
  if (spec_.count > 0) {
    const Vec3 body_point = pose_.orientation.conjugate() * (c.point_world - pose_.position);
    const long i = slice_of(body_point);
    if (i >= 0) {
      slice_force_[static_cast<std::size_t>(i)] += c.force_world;
    } else {
      outside_force_ += c.force_world;
    }
  }
}

void BodyLoadAccumulator::merge(const BodyLoadAccumulator& o) {
  if (o.spec_.count != spec_.count || !(o.pose_.position == pose_.position) ||
      !(o.pose_.orientation.coeffs() == pose_.orientation.coeffs())) {
    throw Error("body loads: merging accumulators of different poses or slice counts");
  }
  count_ += o.count_;
  force_ += o.force_;
  moment_ += o.moment_;
  rolling_ += o.rolling_;
  for (std::size_t i = 0; i < slice_force_.size(); ++i) slice_force_[i] += o.slice_force_[i];
  outside_force_ += o.outside_force_;
}

Vec3 BodyLoadAccumulator::torque_world(const Vec3& about) const {
  // Moment transfer: sum (x - a) x F = sum (x - o) x F - (a - o) x sum F.
  return moment_ - (about - pose_.position).cross(force_) + rolling_;
}

Vec3 BodyLoadAccumulator::force_body() const { return pose_.orientation.conjugate() * force_; }
Vec3 BodyLoadAccumulator::torque_body(const Vec3& about) const {
  return pose_.orientation.conjugate() * torque_world(about);
}
Vec3 BodyLoadAccumulator::rolling_torque_body() const {
  return pose_.orientation.conjugate() * rolling_;
}

double BodyLoadAccumulator::axis_torque(const Vec3& point, const Vec3& axis) const {
  return torque_world(point).dot(axis.normalized());
}

double BodyLoadAccumulator::drive_power(const Vec3& point, const Vec3& axis, double omega) const {
  return -omega * axis_torque(point, axis);
}

double BodyLoadAccumulator::rolling_drive_power(const Vec3& axis, double omega) const {
  return -omega * rolling_.dot(axis.normalized());
}

std::vector<Vec3> BodyLoadAccumulator::slice_forces_body() const {
  std::vector<Vec3> out(slice_force_.size());
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = pose_.orientation.conjugate() * slice_force_[i];
  return out;
}

}  // namespace helica
