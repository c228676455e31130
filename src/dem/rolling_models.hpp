// Rolling-resistance models of the contact law (contact_law.hpp): each is one struct whose
// torque() gives the rolling torque per unit lever on body i from the contact and |F_n|.
#pragma once

#include <cmath>

namespace helica {

// No rolling resistance.
struct RollingNoneModel {
  template <class In, class Out>
  [[gnu::always_inline]] static void torque(const In&, double, Out& o) {
    o.rx = 0;
    o.ry = 0;
    o.rz = 0;
  }
};

// Constant directional torque (SPEC section 2): mu_r |F_n| against the relative spin. A
// constant torque would reverse a nearly stopped relative spin every step (chatter), so it is
// capped at what stops the relative spin within this step.
struct RollingConstantTorqueModel {
  template <class In, class Out>
  [[gnu::always_inline]] static void torque(const In& c, double f_n, Out& o) {
    const double w = std::sqrt(c.wrx * c.wrx + c.wry * c.wry + c.wrz * c.wrz);
    const double mag = c.rolling * std::abs(f_n);
    const double denom = c.dt * (c.lever_i * c.inv_ii + c.lever_j * c.inv_ij);
    const bool on = (w > 0.0) & (c.rolling > 0.0);  // no short circuit: a branch would keep the loop scalar
    const double factor = mag * denom > w ? 1.0 / denom : mag / (on ? w : 1.0);
    const double s = on ? -factor : 0.0;
    o.rx = s * c.wrx;
    o.ry = s * c.wry;
    o.rz = s * c.wrz;
  }
};

}  // namespace helica
