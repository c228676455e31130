#include "dem/contact.hpp"

namespace helica {

PairParams make_pair_params(const Material& a, const Material& b, const Interaction& i) {
  PairParams p;
  p.e_star = 1.0 / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus +
                    (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
  p.g_star = 1.0 / (2.0 * (2.0 - a.poisson_ratio) * (1.0 + a.poisson_ratio) / a.youngs_modulus +
                    2.0 * (2.0 - b.poisson_ratio) * (1.0 + b.poisson_ratio) / b.youngs_modulus);
  const double le = std::log(i.restitution);
  const double beta = le / std::sqrt(le * le + kPi * kPi);
  p.damping_factor = -2.0 * std::sqrt(5.0 / 6.0) * beta;
  p.friction = i.friction;
  p.rolling_friction = i.rolling_friction;
  p.cohesion_energy_density = i.cohesion_energy_density;
  return p;
}

double rayleigh_time(double radius, const Material& m) {
  return kPi * radius * std::sqrt(m.density / m.shear_modulus()) / (0.1631 * m.poisson_ratio + 0.8766);
}

double hertz_contact_time(double m_eff, double r_eff, double e_star, double v) {
  return 2.87 * std::pow(m_eff * m_eff / (r_eff * e_star * e_star * v), 0.2);
}

}  // namespace helica
