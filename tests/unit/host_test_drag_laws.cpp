// Drag laws against the reference values of FORMULAS.md (computed from MFiX's
// formulas) and their analytic limits.
#include <gtest/gtest.h>

#include <cmath>

#include "kernels/drag/drag_laws.hpp"

namespace {

using shoal::drag::DragLaw;
using shoal::drag::Law;

// beta d^2 / mu = DgA (1 - eps) d^2 / mu, for mu = d = 1 and rho chosen so that Re = slip.
double beta_scaled(const DragLaw& law, double eps, double re) {
  return law.coefficient(eps, re, 1.0, 1.0, 1.0) * (1 - eps);
}

TEST(DragLaws, SyamlalOBrienReproducesMfixReferenceValues) {
  const DragLaw so;
  struct Ref { double eps, re, beta, vr; };
  for (const Ref r : {Ref{0.4, 1, 78.384, 0.10457}, Ref{0.4, 100, 235.65, 0.23897}, Ref{0.6, 10, 39.936, 0.31446},
                      Ref{0.9, 10, 4.9982, 0.69732}}) {
    EXPECT_NEAR(beta_scaled(so, r.eps, r.re) / r.beta, 1.0, 1e-4) << "eps " << r.eps << " Re " << r.re;
    EXPECT_NEAR(shoal::drag::syamlal_obrien_vr(r.eps, r.re) / r.vr, 1.0, 1e-4);
  }
}

TEST(DragLaws, IsolatedGrainLimits) {
  // eps = 1: Syamlal-O'Brien is Dalla Valle's sphere (V_r = 1), Wen-Yu is Schiller-Naumann.
  for (double re : {0.1, 1.0, 10.0, 100.0}) {
    EXPECT_NEAR(shoal::drag::syamlal_obrien_vr(1.0, re), 1.0, 1e-12);
    const DragLaw so{Law::syamlal_obrien}, wy{Law::wen_yu};
    EXPECT_NEAR(so.coefficient(1.0, re, 1, 1, 1), 0.75 * shoal::drag::dalla_valle_cd(re) * re, 1e-9 * re);
    EXPECT_NEAR(wy.coefficient(1.0, re, 1, 1, 1), 0.75 * shoal::drag::schiller_naumann_cd(re) * re, 1e-9 * re);
  }
  // Creeping flow: Schiller-Naumann -> Stokes (18 mu / d^2), BVK at eps -> 1 too.
  EXPECT_NEAR(DragLaw{Law::wen_yu}.coefficient(1.0, 1e-9, 1, 1, 1), 18.0, 1e-5);
  EXPECT_NEAR(DragLaw{Law::bvk}.coefficient(1.0, 1e-9, 1, 1, 1), 18.0, 1e-5);
  EXPECT_DOUBLE_EQ(DragLaw{Law::stokes}.coefficient(0.5, 3.0, 1, 1, 1), 18.0);
}

TEST(DragLaws, GidaspowIsErgunInDenseBeds) {
  // Ergun's pressure drop per length: dP/L = 150 mu U (1-eps)^2/(eps^3 d^2) + 1.75 rho U^2 (1-eps)/(eps^3 d),
  // U = eps * slip the superficial velocity; the drag per unit bed volume beta * slip balances it.
  const double eps = 0.42, slip = 0.01, d = 1e-3, rho = 1000, mu = 1e-3;
  const double U = eps * slip;
  const double ergun = 150 * mu * U * (1 - eps) * (1 - eps) / (eps * eps * eps * d * d) +
                       1.75 * rho * U * U * (1 - eps) / (eps * eps * eps * d);
  const double drag = DragLaw{Law::gidaspow}.coefficient(eps, slip, d, rho, mu) * (1 - eps) * slip;
  // Steady fluid momentum: eps dP/L = beta slip (the drag per bed volume balances the pressure force on
  // the fluid fraction), so Gidaspow's dense branch is Ergun's law exactly.
  EXPECT_NEAR(drag / (ergun * eps), 1.0, 1e-12);
}

TEST(DragLaws, StudyGrainTerminalVelocityMatchesDallaValleClosedForm) {
  // d = 1 mm, rho_s = 2500, water: Ar = 14715, Re_t ~ 134, v_t ~ 0.134 m/s (FORMULAS.md).
  const double d = 1e-3, rho_s = 2500, rho_f = 1000, mu = 1e-3, g = 9.81;
  const double ar = rho_f * (rho_s - rho_f) * g * d * d * d / (mu * mu);
  const double sqrt_re = (-4.8 + std::sqrt(23.04 + 5.04 * std::sqrt(ar / 3))) / 1.26;
  const double vt_closed = sqrt_re * sqrt_re * mu / (rho_f * d);
  const double vt = shoal::drag::terminal_velocity(DragLaw{}, 1.0, d, rho_s, rho_f, mu, g);
  EXPECT_NEAR(ar, 14715, 1);
  EXPECT_NEAR(vt / vt_closed, 1.0, 1e-9);
  EXPECT_NEAR(vt, 0.134, 0.002);
}

TEST(DragLaws, AllLawsAreFiniteAndIncreaseWithSolidsFraction) {
  for (Law law : {Law::syamlal_obrien, Law::wen_yu, Law::gidaspow, Law::di_felice, Law::bvk}) {
    const DragLaw dl{law};
    for (double slip : {0.0, 1e-4, 0.01, 0.3}) {
      double previous = 0;
      for (double eps : {0.99, 0.9, 0.7, 0.5, 0.4}) {
        const double c = dl.coefficient(eps, slip, 1e-3, 1000, 1e-3);
        ASSERT_TRUE(std::isfinite(c)) << int(law);
        EXPECT_GT(c, previous) << "law " << int(law) << " eps " << eps << " slip " << slip;
        previous = c;
      }
    }
  }
}

}  // namespace
