// Soft-sphere contact laws for grain–grain and grain–wall pairs.
//
// Both laws share one tangential model: a spring with history xi (the
// accumulated tangential displacement), rotated into the current tangent
// plane every step with its length kept, a tangential dashpot, and a Coulomb
// cap mu*|F_n| under which the spring is shortened so that the elastic force
// equals the cap (sliding); the dashpot acts only while the spring sticks.
// Normal damping has the form c_n = gamma*sqrt(m* S_n)
// with S_n = dF_n/d(delta); for Hertz this makes the coefficient of
// restitution independent of impact speed (Tsuji et al. 1992), and gamma is
// chosen on the host (dem/restitution.hpp) so that the realised restitution
// equals the input one.
#pragma once

#include "../vec3.hpp"

namespace shoal::contact {

enum class Model : int { hertz_mindlin = 0, linear = 1 };

/// Parameters of one material pair (grain–grain or grain–wall), SI units.
struct PairLaw {
  Model model = Model::hertz_mindlin;
  double effective_modulus = 0;   ///< E* (Hertz)
  double effective_shear = 0;     ///< G* (Mindlin)
  double damping_gamma = 0;       ///< c = gamma*sqrt(m* S) for normal and tangential
  double friction = 0;            ///< Coulomb coefficient mu
  double rolling_friction = 0;    ///< mu_r: rolling torque mu_r R* F_n (0: off)
  /// alpha in (0, 1]: the rolling torque is at most alpha I* |w_rel| / dt, the torque that
  /// would stop the pair's relative spin in 1/alpha steps (0: no limit, the constant torque).
  double rolling_spin_limit = 0;
  /// 1: the rolling torque is an elastic-plastic spring on the relative rotation (history in
  /// the contact, like the tangential spring) capped at mu_r R* F_n; 0: the constant torque.
  int rolling_spring = 0;
  double linear_normal_stiffness = 0;      ///< k_n (linear)
  double linear_tangential_stiffness = 0;  ///< k_t (linear)
  int allow_attraction = 0;  ///< 1: the dashpot may pull at the end of a contact (MFiX)
  double tangential_damping_ratio = 0;  ///< sqrt(k_t / S_n), set by finalize()

  /// Derived constants; call after setting the parameters above (host).
  void finalize() {
    if (model == Model::hertz_mindlin)
      tangential_damping_ratio = effective_modulus > 0 ? shoal::sqrt(4.0 * effective_shear / effective_modulus) : 0.0;
    else
      tangential_damping_ratio =
          linear_normal_stiffness > 0 ? shoal::sqrt(linear_tangential_stiffness / linear_normal_stiffness) : 0.0;
  }

  /// Elastic normal force magnitude and its stiffness S_n = dF/d(delta).
  KOKKOS_INLINE_FUNCTION void normal_elastic(double delta, double r_eff, double& force,
                                             double& stiffness) const {
    if (model == Model::hertz_mindlin) {
      const double a = shoal::sqrt(r_eff * delta);  // contact radius
      force = (4.0 / 3.0) * effective_modulus * a * delta;
      stiffness = 2.0 * effective_modulus * a;
    } else {
      force = linear_normal_stiffness * delta;
      stiffness = linear_normal_stiffness;
    }
  }

  KOKKOS_INLINE_FUNCTION double tangential_stiffness(double delta, double r_eff) const {
    return model == Model::hertz_mindlin ? 8.0 * effective_shear * shoal::sqrt(r_eff * delta)
                                         : linear_tangential_stiffness;
  }
};

/// An elastic-plastic spring with a dashpot, the tangential and the rolling spring's common
/// rule: force -k stretch; past the cap the stretch is shortened so that the elastic force
/// equals the cap and only the cap dissipates (a dashpot there could push the grain forward
/// once k grows with the overlap); below it the dashpot -c rate is added and the total capped.
/// Updates `stretch` and returns the force.
KOKKOS_FORCEINLINE_FUNCTION Vec3 capped_spring(Vec3& stretch, double k, double c, const Vec3& rate, double cap) {
  Vec3 f = -k * stretch;
  const double spring_len2 = norm2(f);
  if (spring_len2 > cap * cap) {
    const double scale = cap / shoal::sqrt(spring_len2);
    stretch *= scale;
    f *= scale;
  } else {
    f -= c * rate;
    const double f_len2 = norm2(f);
    if (f_len2 > cap * cap) f *= cap / shoal::sqrt(f_len2);
  }
  return f;
}

/// Output of one contact evaluation.
struct ContactForce {
  Vec3 force;          ///< force on grain i (normal + tangential)
  Vec3 tangential;     ///< tangential part, on i, acting at the contact point
  Vec3 rolling_torque; ///< rolling-resistance torque on i (zero when off)
  double normal = 0;   ///< normal force (repulsive > 0; < 0 only with allow_attraction)
};

/// The law every contact shares once its normal elasticity is known: the normal dashpot
/// c_n = gamma sqrt(m* S_n) and the clip at zero force (unless attraction is allowed), the
/// tangential spring rotated into the current tangent plane with its length kept and
/// stretched by dt v_t, and its Coulomb cap mu |F_n| (capped_spring's rule). Written once,
/// branch-free (both sides of each test computed, one selected), on the components of one
/// pair: evaluate_contact calls it for one pair, ContactLanes (contact_lanes.hpp) in a SIMD
/// loop over its lanes.
///   in:  f_elastic, s_n = dF/d(delta), k_t, m*, the unit normal n (i to j), the contact
///        point's relative velocity w, the spring s (updated in place)
///   out: fn (the normal force, repulsive > 0) and the tangential force t on i
/// The law's constants contact_core reads, taken out of the PairLaw once per pass (the lanes)
/// or per pair (evaluate_contact).
struct CoreConstants {
  double gamma, tangential_damping_ratio, friction, floor_fn;
};
KOKKOS_INLINE_FUNCTION CoreConstants core_constants(const PairLaw& law) {
  return {law.damping_gamma, law.tangential_damping_ratio, law.friction, law.allow_attraction ? -1e308 : 0.0};
}

/// The spring comes in as values (s0, s1, s2) and goes out through references (x0, x1, x2),
/// with the normal force fn and the tangential force t on i: the lanes bind the outputs to
/// locals (bound to their arrays, the spring became masked stores behind branches on the
/// sliding lanes, slower), a single pair to its spring.
KOKKOS_FORCEINLINE_FUNCTION void contact_core(const CoreConstants law, double f_elastic, double s_n, double k_t,
                                              double m_eff, double n0, double n1, double n2, double w0,
                                              double w1, double w2, const double s0, const double s1,
                                              const double s2, double dt, double& fn, double& t0, double& t1,
                                              double& t2, double& x0, double& x1, double& x2) {
  const double floor_fn = law.floor_fn;
  const double vn = w0 * n0 + w1 * n1 + w2 * n2;  // > 0 while approaching
  const double c_n = law.gamma * shoal::sqrt(m_eff * s_n);
  // By default no attraction: a damped contact releases when the total force reaches zero.
  const double fn_raw = f_elastic + c_n * vn;
  fn = floor_fn < fn_raw ? fn_raw : floor_fn;
  const double vt0 = w0 - vn * n0, vt1 = w1 - vn * n1, vt2 = w2 - vn * n2;
  // The spring rotated into the tangent plane keeping its length: scale 1/sqrt(1 - c^2), c the
  // normal fraction of s, by its series when the turn is small (each step).
  const double s_len2 = s0 * s0 + s1 * s1 + s2 * s2;
  const double xn = s0 * n0 + s1 * n1 + s2 * n2;
  const double c2 = xn * xn / (s_len2 > 0 ? s_len2 : 1.0);
  const double root = 1.0 / shoal::sqrt(c2 < 1.0 ? 1.0 - c2 : 1.0);
  const double turned = c2 < 1.0 ? root : 0.0;
  const double scale = c2 < 1e-4 ? 1.0 + c2 * (0.5 + 0.375 * c2) : turned;
  x0 = (s0 - xn * n0) * scale;
  x1 = (s1 - xn * n1) * scale;
  x2 = (s2 - xn * n2) * scale;
  x0 += dt * vt0;
  x1 += dt * vt1;
  x2 += dt * vt2;
  // capped_spring with k_t, c_t = gamma sqrt(m* k_t) and the Coulomb cap: gross sliding
  // shortens the spring onto the cap.
  const double c_t = c_n * law.tangential_damping_ratio;
  const double cap = law.friction * (fn < 0 ? -fn : fn);
  const double f0 = -k_t * x0, f1 = -k_t * x1, f2 = -k_t * x2;
  const double spring_len2 = f0 * f0 + f1 * f1 + f2 * f2;
  const bool sliding = spring_len2 > cap * cap;
  const double slide = cap / shoal::sqrt(sliding ? spring_len2 : 1.0);
  const double d0 = f0 - c_t * vt0, d1 = f1 - c_t * vt1, d2 = f2 - c_t * vt2;
  const double d_len2 = d0 * d0 + d1 * d1 + d2 * d2;
  const bool capped = d_len2 > cap * cap;
  const double cut = cap / shoal::sqrt(capped ? d_len2 : 1.0);
  const double ks = sliding ? slide : 1.0;
  const double ds = capped ? cut : 1.0;
  x0 *= ks;
  x1 *= ks;
  x2 *= ks;
  t0 = sliding ? f0 * slide : d0 * ds;
  t1 = sliding ? f1 * slide : d1 * ds;
  t2 = sliding ? f2 * slide : d2 * ds;
}

/// Force on grain i from a contact with overlap delta > 0.
///
/// n      unit normal from i towards its partner
/// v_rel  velocity of i's contact point relative to the partner's
/// w_rel  angular velocity of i relative to the partner (rolling resistance)
/// xi     tangential spring, updated in place (the contact history)
/// i_eff  reduced moment of inertia I_i I_j / (I_i + I_j) (I_i against a wall); read only
///        with rolling resistance under a rolling_spin_limit or a rolling spring
/// theta  the rolling spring (accumulated relative rotation, rad), updated in place; with
///        law.rolling_spring and theta given the rolling torque is that spring's, otherwise
///        the constant torque
KOKKOS_INLINE_FUNCTION ContactForce evaluate_contact(const PairLaw& law, double delta,
                                                     double r_eff, double m_eff, const Vec3& n,
                                                     const Vec3& v_rel, const Vec3& w_rel,
                                                     Vec3& xi, double dt, double i_eff = 0,
                                                     Vec3* theta = nullptr) {
  ContactForce out;
  double f_elastic = 0, s_n = 0;
  law.normal_elastic(delta, r_eff, f_elastic, s_n);
  const double k_t = law.tangential_stiffness(delta, r_eff);
  double fn = 0;
  Vec3 ft;
  contact_core(core_constants(law), f_elastic, s_n, k_t, m_eff, n.x, n.y, n.z, v_rel.x, v_rel.y, v_rel.z, xi.x, xi.y,
               xi.z, dt, fn, ft.x, ft.y, ft.z, xi.x, xi.y, xi.z);
  out.normal = fn;
  out.tangential = ft;
  out.force = ft - fn * n;

  if (law.rolling_spring && theta != nullptr) {
    // Elastic-plastic rolling spring (type C of Ai et al. 2011): torque -k_r theta with
    // k_r = 2.25 mu_r^2 R*^2 S_n, a dashpot gamma sqrt(I* k_r) while it sticks, and under
    // rolling (|k_r theta| > mu_r R* F_n) the spring shortened onto that cap. A pair at rest
    // keeps its torque: no creep and no chatter, unlike the constant torque.
    if (law.rolling_friction > 0) {
      const double mr = law.rolling_friction * r_eff;
      const double k_r = 2.25 * mr * mr * s_n;
      Vec3 th = *theta + dt * w_rel;
      out.rolling_torque =
          capped_spring(th, k_r, law.damping_gamma * shoal::sqrt(i_eff * k_r), w_rel, mr * shoal::fabs(fn));
      *theta = th;
    } else {
      *theta = Vec3{};
    }
  } else if (law.rolling_friction > 0) {
    const double w_len = norm(w_rel);
    if (w_len > 0) {
      double torque = law.rolling_friction * r_eff * fn;
      // A constant torque reverses a spin below torque dt / I* every step (bang-bang chatter of
      // that amplitude: ~10^3 rad/s on 1 mm grains of 10 GPa under 100 kPa); the limit makes it
      // a dashpot there instead.
      if (law.rolling_spin_limit > 0 && torque > 0)
        torque = shoal::min(torque, law.rolling_spin_limit * i_eff * w_len / dt);
      out.rolling_torque = (-torque / w_len) * w_rel;
    }
  }
  return out;
}

/// Contact duration of an elastic Hertz impact (Johnson 1985), used for the time step.
KOKKOS_INLINE_FUNCTION double hertz_contact_time(double m_eff, double r_eff, double e_star,
                                                 double impact_speed) {
  return 2.868 * shoal::pow(m_eff * m_eff / (r_eff * e_star * e_star * impact_speed), 0.2);
}

/// Largest overlap of an elastic Hertz impact.
KOKKOS_INLINE_FUNCTION double hertz_max_overlap(double m_eff, double r_eff, double e_star,
                                                double impact_speed) {
  return shoal::pow(15.0 * m_eff * impact_speed * impact_speed /
                        (16.0 * e_star * shoal::sqrt(r_eff)),
                    0.4);
}

/// Half period of the damped linear oscillator (linear spring–dashpot contact time).
KOKKOS_INLINE_FUNCTION double linear_contact_time(double m_eff, double k_n, double gamma) {
  // c = gamma*sqrt(m k): omega^2 = k/m - (c/2m)^2 = (k/m)(1 - gamma^2/4)
  const double w2 = (k_n / m_eff) * (1.0 - 0.25 * gamma * gamma);
  return pi / shoal::sqrt(shoal::max(w2, 1e-300));
}

}  // namespace shoal::contact
