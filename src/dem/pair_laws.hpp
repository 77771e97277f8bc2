// Turning materials into contact-law parameters, and the DEM time-step rule.
#pragma once

#include <string>

#include "core/scene.hpp"
#include "kernels/contact/contact_law.hpp"

namespace shoal::dem {

/// Law for a grain of material `grain` against a body of modulus E_b, Poisson nu_b.
contact::PairLaw make_pair_law(const core::ContactSpec& spec, const core::GrainMaterial& grain,
                               double body_modulus, double body_poisson, double restitution,
                               double friction);

/// Contact duration of a pair at impact speed v (Hertz: elastic impact; linear: damped half period).
double pair_contact_time(const contact::PairLaw& law, double m_eff, double r_eff,
                         double impact_speed);

/// Fills scene.time.{contact_time, contact_time_pair, stability_limit, dt} from the smallest
/// grain diameter `d_min` and validates a user dt: returns why a given dt is refused, or "".
std::string resolve_time_step(core::Scene& scene, double d_min);

/// Dimensionless factors behind the stability limit: a user dt larger than
/// contact_time / kMinStepsPerContact is refused unless time.force_dt = true.
inline constexpr double kMinStepsPerContact = 10.0;

}  // namespace shoal::dem
