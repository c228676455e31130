#include "rft/plates.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/units.hpp"
#include "rft/alpha.hpp"

namespace helica {

std::string rft_model_name(RftModel m) {
  return m == RftModel::Li2013Plane ? "li2013_2d" : "treers2021";
}

std::string rft_model_description(RftModel m) {
  if (m == RftModel::Li2013Plane) {
    return "2D RFT of Li, Zhang & Goldman (2013) in the vertical plane holding each plate's "
           "velocity (normal projected into it, stress scaled by the projected normal's length; "
           "in-plane sliding ignored)";
  }
  return "3D extension after Treers, Cao & Stuart (2021): velocity split into the vertical "
         "plane holding the normal (2D RFT) and horizontal sliding along the plate (in-plane "
         "drag alpha_x(0,0)), added with linear (unfitted) weights";
}

std::optional<RftModel> parse_rft_model(std::string_view name) {
  if (name == "li2013_2d") return RftModel::Li2013Plane;
  if (name == "treers2021") return RftModel::Treers2021;
  return std::nullopt;
}

double RftSettings::sliding_alpha() const {
  if (in_plane_alpha) return *in_plane_alpha;
  return rft_series_x(coefficients, 1.0, 0.0, 1.0, 0.0);
}

RftBody::RftBody(TriangleMesh mesh, bool two_sided) : mesh_(std::move(mesh)), two_sided_(two_sided) {
  const std::size_t nv = mesh_.vertices.size(), nt = mesh_.size();
  facet_normals_.resize(nt);
  areas_.resize(nt);
  std::vector<std::array<double, 3>> corner_angle(nt);
  std::vector<std::uint32_t> degree(nv + 1, 0);
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      if (mesh_.triangles[t][k] >= nv) {
        throw Error(fmt::format("RFT body: triangle {} refers to vertex {} but the mesh has {}", t,
                                mesh_.triangles[t][k], nv));
      }
      ++degree[mesh_.triangles[t][k] + 1];
    }
    facet_normals_[t] = mesh_.normal(t);
    areas_[t] = mesh_.area(t);
    total_area_ += areas_[t];
    for (int k = 0; k < 3; ++k) {
      const Vec3 a = mesh_.vertex(t, (k + 1) % 3) - mesh_.vertex(t, k);
      const Vec3 b = mesh_.vertex(t, (k + 2) % 3) - mesh_.vertex(t, k);
      const double na = a.norm(), nb = b.norm();
      corner_angle[t][k] = (na > 0.0 && nb > 0.0) ? std::acos(std::clamp(a.dot(b) / (na * nb), -1.0, 1.0)) : 0.0;
    }
  }
  // Vertex -> incident triangles (compressed rows).
  for (std::size_t v = 0; v < nv; ++v) degree[v + 1] += degree[v];
  std::vector<std::uint32_t> incident(degree[nv]);
  std::vector<std::uint32_t> fill(degree.begin(), degree.end() - 1);
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) incident[fill[mesh_.triangles[t][k]]++] = static_cast<std::uint32_t>(t);
  }
  const double cos_crease = std::cos(deg_to_rad(kCreaseDeg));
  normals_.resize(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const Vec3& nf = facet_normals_[t];
    Vec3 sum = Vec3::Zero();
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = mesh_.triangles[t][k];
      Vec3 corner = Vec3::Zero();
      for (std::uint32_t i = degree[v]; i < degree[v + 1]; ++i) {
        const std::uint32_t u = incident[i];
        if (facet_normals_[u].dot(nf) < cos_crease) continue;
        const auto& tri = mesh_.triangles[u];
        const int ku = tri[0] == v ? 0 : (tri[1] == v ? 1 : 2);
        corner += corner_angle[u][ku] * facet_normals_[u];
      }
      if (corner.norm() > 0.0) sum += corner.normalized();
    }
    normals_[t] = sum.norm() > 0.0 ? Vec3(sum.normalized()) : nf;
  }
}

SubmergedPart submerged_part(const Vec3& p0, const Vec3& p1, const Vec3& p2, double d0, double d1,
                             double d2) {
  SubmergedPart out;
  const Vec3* p[3] = {&p0, &p1, &p2};
  const double d[3] = {d0, d1, d2};
  const int npos = (d0 > 0.0) + (d1 > 0.0) + (d2 > 0.0);
  if (npos == 0) return out;
  const double area = 0.5 * (p1 - p0).cross(p2 - p0).norm();
  // Integral of a linear field over a triangle and its first moment, from the mass matrix of
  // linear elements: int phi_i phi_j = A (1 + delta_ij) / 12.
  const auto whole = [](double a, const Vec3& x0, const Vec3& x1, const Vec3& x2, double e0,
                        double e1, double e2, SubmergedPart& r, double sign) {
    r.depth_area += sign * a * (e0 + e1 + e2) / 3.0;
    r.moment += sign * a / 12.0 * ((x0 + x1 + x2) * (e0 + e1 + e2) + x0 * e0 + x1 * e1 + x2 * e2);
  };
  if (npos == 3) {
    out.area = area;
    whole(area, p0, p1, p2, d0, d1, d2, out, 1.0);
    return out;
  }
  if (npos == 1) {
    const int a = d0 > 0.0 ? 0 : (d1 > 0.0 ? 1 : 2);
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const double tb = d[a] / (d[a] - d[b]), tc = d[a] / (d[a] - d[c]);
    const Vec3 qb = *p[a] + tb * (*p[b] - *p[a]);
    const Vec3 qc = *p[a] + tc * (*p[c] - *p[a]);
    out.area = area * tb * tc;
    whole(out.area, *p[a], qb, qc, d[a], 0.0, 0.0, out, 1.0);
    return out;
  }
  // Two vertices submerged: the whole triangle minus the dry corner at vertex c (where the
  // linear field is negative, so subtracting it removes the negative part).
  const int c = d0 <= 0.0 ? 0 : (d1 <= 0.0 ? 1 : 2);
  const int a = (c + 1) % 3, b = (c + 2) % 3;
  whole(area, p0, p1, p2, d0, d1, d2, out, 1.0);
  out.area = area;
  if (d[c] < 0.0) {
    const double ta = d[c] / (d[c] - d[a]), tb = d[c] / (d[c] - d[b]);
    const Vec3 qa = *p[c] + ta * (*p[a] - *p[c]);
    const Vec3 qb = *p[c] + tb * (*p[b] - *p[c]);
    const double corner = area * ta * tb;
    whole(corner, *p[c], qa, qb, d[c], 0.0, 0.0, out, -1.0);
    out.area -= corner;
  }
  return out;
}

namespace {

// cos 2 beta, sin 2 beta of the plate line in a 2D frame (x_hat, z), from the normal's
// components there; beta only matters modulo pi, so either face's normal gives the same.
inline void double_beta(double ne, double nz, double& cos2b, double& sin2b) {
  const double m2 = ne * ne + nz * nz;
  cos2b = (nz * nz - ne * ne) / m2;
  sin2b = -2.0 * ne * nz / m2;
}

inline Vec3 horizontal_unit(const Vec3& a, const Vec3& fallback_source) {
  Vec3 h(a.x(), a.y(), 0.0);
  double len = h.norm();
  if (len > 1e-9) return h / len;
  h = Vec3(fallback_source.x(), fallback_source.y(), 0.0);
  len = h.norm();
  if (len > 1e-9) return h / len;
  return Vec3::UnitX();
}

}  // namespace

bool rft_unit_stress(const RftSettings& s, double sliding_alpha, const Vec3& n, const Vec3& v_hat,
                     Vec3& stress, double* angles) {
  if (!(n.dot(v_hat) > s.lead_tolerance)) return false;
  const RftCoefficients& c = s.coefficients;
  if (s.model == RftModel::Li2013Plane) {
    const Vec3 ex = horizontal_unit(v_hat, n);
    const double cosg = v_hat.dot(ex), sing = -v_hat.z();
    const double ne = n.dot(ex), nz = n.z();
    const double in_plane = std::sqrt(ne * ne + nz * nz);
    if (in_plane < 1e-9) return false;
    double cos2b, sin2b;
    double_beta(ne, nz, cos2b, sin2b);
    const Alpha a = rft_alpha_trig(c, cos2b, sin2b, cosg, sing);
    // Weighted by the normal's length in the plane (the plate's area projected onto it), so a
    // plate turning edge-on to the motion plane fades out instead of acting face-on.
    stress = in_plane * (-a.x * ex + a.z * Vec3::UnitZ());
    if (angles) {
      angles[0] = 0.5 * std::atan2(sin2b, cos2b);
      angles[1] = std::atan2(sing, cosg);
    }
    return true;
  }
  // Treers-style split. e2: horizontal direction of the normal (of the motion for a level
  // plate); e1 = e2 x z lies in the plate and is horizontal.
  const Vec3 e2 = horizontal_unit(n, v_hat);
  const Vec3 e1(e2.y(), -e2.x(), 0.0);
  const double u1 = v_hat.dot(e1);
  const Vec3 v23 = v_hat - u1 * e1;
  const double w23 = v23.norm();
  stress = -sliding_alpha * u1 * e1;
  double beta = 0.0, gamma = 0.0;
  if (w23 > 1e-12) {
    const double cosg = v23.dot(e2) / w23, sing = -v23.z() / w23;
    double cos2b, sin2b;
    double_beta(n.dot(e2), n.z(), cos2b, sin2b);
    const Alpha a = rft_alpha_trig(c, cos2b, sin2b, cosg, sing);
    stress += w23 * (-a.x * e2 + a.z * Vec3::UnitZ());
    if (angles) {
      beta = 0.5 * std::atan2(sin2b, cos2b);
      gamma = std::atan2(sing, cosg);
    }
  }
  if (angles) {
    angles[0] = beta;
    angles[1] = gamma;
  }
  return true;
}

RftEvaluator::RftEvaluator(const RftBody& body, RftSettings settings)
    : body_(&body), settings_(std::move(settings)), sliding_alpha_(settings_.sliding_alpha()) {
  if (!(settings_.zeta > 0.0) || !std::isfinite(settings_.zeta)) {
    throw Error(fmt::format("RFT: zeta must be > 0, got {} N/m^3", settings_.zeta));
  }
}

RftLoad RftEvaluator::evaluate(const Pose& pose, const Vec3& velocity, const Vec3& omega,
                               const FreeSurface& surface, std::vector<PlateState>* plates) const {
  const TriangleMesh& mesh = body_->mesh();
  const Mat3 R = pose.orientation.toRotationMatrix();
  const Vec3& origin = pose.position;
  const std::size_t nv = mesh.vertices.size();
  world_.resize(nv);
  depth_.resize(nv);
  for (std::size_t i = 0; i < nv; ++i) {
    world_[i] = R * mesh.vertices[i] + origin;
    depth_[i] = surface.depth(world_[i]);
  }
  if (plates) plates->assign(mesh.size(), PlateState{});
  RftLoad load;
  const double zeta = settings_.zeta;
  const bool two_sided = body_->two_sided();
  for (std::size_t t = 0; t < mesh.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const double d0 = depth_[tri[0]], d1 = depth_[tri[1]], d2 = depth_[tri[2]];
    if (!(d0 > 0.0 || d1 > 0.0 || d2 > 0.0)) continue;
    const double area = body_->area(t);
    if (!(area > 0.0)) continue;
    const Vec3& p0 = world_[tri[0]];
    const Vec3& p1 = world_[tri[1]];
    const Vec3& p2 = world_[tri[2]];
    const SubmergedPart part = submerged_part(p0, p1, p2, d0, d1, d2);
    load.submerged_area += part.area;
    if (!(part.depth_area > 0.0)) continue;
    // The plate moves with the velocity of its centroid (the plate model of RFT); the force
    // acts at the depth-weighted centroid, which is where the resultant of a stress growing
    // linearly with depth sits.
    const Vec3 centroid = (p0 + p1 + p2) / 3.0;
    const Vec3 v = velocity + omega.cross(centroid - origin);
    const double speed = v.norm();
    if (!(speed > 0.0)) continue;
    const Vec3 v_hat = v / speed;
    Vec3 n = R * body_->normal(t);
    if (two_sided && n.dot(v_hat) < 0.0) n = -n;
    Vec3 unit;
    double angles[2] = {0.0, 0.0};
    if (!rft_unit_stress(settings_, sliding_alpha_, n, v_hat, unit, plates ? angles : nullptr)) {
      if (plates) {
        PlateState& ps = (*plates)[t];
        ps.submerged_area = part.area;
        ps.depth_area = part.depth_area;
        ps.point = part.moment / part.depth_area;
      }
      continue;
    }
    const Vec3 f = zeta * part.depth_area * unit;
    const Vec3 point = part.moment / part.depth_area;
    load.force += f;
    load.torque += (point - origin).cross(f);
    load.active_plates += 1;
    load.active_area += part.area;
    if (plates) {
      PlateState& ps = (*plates)[t];
      ps.force = f;
      ps.point = point;
      ps.depth_area = part.depth_area;
      ps.submerged_area = part.area;
      ps.beta = angles[0];
      ps.gamma = angles[1];
      ps.leading = true;
    }
  }
  return load;
}

TriangleMesh subdivide_mesh(const TriangleMesh& mesh) {
  TriangleMesh out;
  out.vertices = mesh.vertices;
  std::unordered_map<std::uint64_t, std::uint32_t> midpoint;
  const auto mid = [&](std::uint32_t a, std::uint32_t b) {
    const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
    auto it = midpoint.find(key);
    if (it != midpoint.end()) return it->second;
    const auto idx = static_cast<std::uint32_t>(out.vertices.size());
    out.vertices.push_back(0.5 * (mesh.vertices[a] + mesh.vertices[b]));
    midpoint.emplace(key, idx);
    return idx;
  };
  out.triangles.reserve(mesh.triangles.size() * 4);
  for (const auto& t : mesh.triangles) {
    const std::uint32_t m01 = mid(t[0], t[1]), m12 = mid(t[1], t[2]), m20 = mid(t[2], t[0]);
    out.triangles.push_back({t[0], m01, m20});
    out.triangles.push_back({m01, t[1], m12});
    out.triangles.push_back({m20, m12, t[2]});
    out.triangles.push_back({m01, m12, m20});
  }
  return out;
}

}  // namespace helica
