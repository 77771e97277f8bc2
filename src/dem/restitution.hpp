// Choosing the normal damping so that a binary impact rebounds with the
// restitution the scene asks for.
//
// With c_n = gamma*sqrt(m* S_n) the equation of a normal impact, scaled by the
// impact speed, has gamma as its only parameter (for Hertz and for the linear
// spring alike), so the realised restitution is a function e(gamma) of the
// model alone. We integrate that dimensionless equation once on the host and
// invert it by bisection. By default the normal force is clipped at zero (no
// attraction); MFiX does not clip, which is why its restitution drifts less
// than the clipped law would with the same constant. The closed forms used by MFiX and LIGGGHTS are kept
// as options; they realise a restitution that differs from the input.
#pragma once

#include <string>

#include "kernels/contact/contact_law.hpp"

namespace shoal::dem {

/// Restitution realised by a normal impact with damping parameter gamma.
double realised_restitution(contact::Model model, double gamma, bool allow_attraction = false);

/// gamma whose realised restitution is e (e in (0, 1]); exact to ~1e-9 in e.
double damping_gamma_exact(contact::Model model, double restitution, bool allow_attraction = false);

/// MFiX's eta_n (MFiX lets the dashpot pull: use with allow_attraction) = 2 sqrt(k_n m*) |ln e| / sqrt(pi^2 + ln^2 e) written as gamma.
double damping_gamma_mfix(contact::Model model, double restitution);

/// The Tsuji-type constant of LIGGGHTS/EDEM: 2 sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2).
double damping_gamma_tsuji(contact::Model model, double restitution);

/// Dispatch on the scene's contact.damping ("exact", "mfix", "tsuji").
double damping_gamma(const std::string& rule, contact::Model model, double restitution);

}  // namespace shoal::dem
