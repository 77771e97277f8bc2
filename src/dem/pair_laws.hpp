// Turning materials into contact-law parameters, and the DEM time-step rule.
#pragma once

#include <string>

#include "core/scene.hpp"
#include "dem/scene_checks.hpp"
#include "kernels/contact/contact_law.hpp"

namespace shoal::dem {

/// Law for a grain of material `grain` against a body of modulus E_b, Poisson nu_b.
contact::PairLaw make_pair_law(const core::ContactSpec& spec, const core::GrainMaterial& grain,
                               double body_modulus, double body_poisson, double restitution,
                               double friction);

/// Contact duration of a pair at impact speed v (Hertz: elastic impact; linear: damped half period).
double pair_contact_time(const contact::PairLaw& law, double m_eff, double r_eff,
                         double impact_speed);


}  // namespace shoal::dem
