#include "dem/pair_laws.hpp"

#include <cmath>
#include <sstream>

#include "dem/restitution.hpp"

namespace shoal::dem {

contact::PairLaw make_pair_law(const core::ContactSpec& spec, const core::GrainMaterial& grain,
                               double body_modulus, double body_poisson, double restitution,
                               double friction) {
  contact::PairLaw law;
  law.model = spec.model == "linear" ? contact::Model::linear : contact::Model::hertz_mindlin;
  const double e1 = grain.youngs_modulus, n1 = grain.poisson_ratio;
  const double e2 = body_modulus, n2 = body_poisson;
  law.effective_modulus = 1.0 / ((1 - n1 * n1) / e1 + (1 - n2 * n2) / e2);
  const double g1 = e1 / (2 * (1 + n1)), g2 = e2 / (2 * (1 + n2));
  law.effective_shear = 1.0 / ((2 - n1) / g1 + (2 - n2) / g2);
  law.damping_gamma = damping_gamma(spec.damping, law.model, restitution);
  law.allow_attraction = spec.damping == "mfix" ? 1 : 0;  // as MFiX: the dashpot may pull
  law.friction = friction;
  law.rolling_friction = spec.rolling_friction;
  law.rolling_spin_limit = spec.rolling_spin_limit;
  law.rolling_spring = spec.rolling_model == "spring" ? 1 : 0;
  law.linear_normal_stiffness = spec.linear_normal_stiffness;
  law.linear_tangential_stiffness = spec.linear_normal_stiffness * spec.linear_stiffness_ratio;
  law.finalize();
  return law;
}

double pair_contact_time(const contact::PairLaw& law, double m_eff, double r_eff,
                         double impact_speed) {
  if (law.model == contact::Model::hertz_mindlin)
    return contact::hertz_contact_time(m_eff, r_eff, law.effective_modulus, impact_speed);
  return contact::linear_contact_time(m_eff, law.linear_normal_stiffness, law.damping_gamma);
}

std::string resolve_time_step(core::Scene& scene, double d_min) {
  const auto& p = scene.particles;
  const double r = 0.5 * d_min;
  const double m = p.material.density * 4.0 / 3.0 * M_PI * r * r * r;
  const auto gg = make_pair_law(scene.contact, p.material, p.material.youngs_modulus,
                                p.material.poisson_ratio, scene.contact.restitution,
                                scene.contact.friction);
  double tc = pair_contact_time(gg, 0.5 * m, 0.5 * r, scene.time.impact_velocity);
  std::string which = "grain-grain";
  for (const auto& w : scene.walls) {
    const auto gw = make_pair_law(scene.contact, p.material, w.youngs_modulus, w.poisson_ratio,
                                  w.restitution, w.friction);
    const double t = pair_contact_time(gw, m, r, scene.time.impact_velocity);
    if (t < tc) {
      tc = t;
      which = "grain-wall '" + w.name + "'";
    }
  }
  auto& time = scene.time;
  time.contact_time = tc;
  time.contact_time_pair = which;
  time.stability_limit = tc / kMinStepsPerContact;
  if (!time.dt_given) {
    time.dt = tc / time.dt_factor;
  } else if (time.dt > time.stability_limit && !time.force_dt) {
    std::ostringstream s;
    s.precision(4);
    s << time.dt
      << " s is above the stability limit " << time.stability_limit << " s (contact time " << tc
      << " s of the smallest " << which << " pair at time.impact_velocity = "
      << time.impact_velocity << " m/s, divided by " << kMinStepsPerContact
      << "); lower it or set time.force_dt = true";
    return s.str();
  }
  return {};
}

}  // namespace shoal::dem
