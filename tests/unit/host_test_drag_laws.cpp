// Drag laws against their published formulas, re-derived here, and their analytic limits.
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

// Syamlal, Rogers & O'Brien (1993), "MFIX documentation: theory guide", DOE/METC-94/1004,
// as MFiX implements it (drag_type SYAM_OBRIEN, C1 = 0.8, D1 = 2.65): Re = d v rho / mu,
// A = eps^4.14, B = 0.8 eps^1.28 (eps <= 0.85) or eps^2.65, V_r = (A - 0.06 Re +
// sqrt((0.06 Re)^2 + 0.12 Re (2B - A) + A^2)) / 2, Dalla Valle C_D(Re) = (0.63 + 4.8 / sqrt(Re))^2,
// beta d^2 / mu = 0.75 eps (1 - eps) C_D(Re / V_r) (Re / V_r) / V_r, written out here.
double syamlal_obrien_reference(double eps, double re, double& vr) {
  const double a = std::pow(eps, 4.14), b = eps <= 0.85 ? 0.8 * std::pow(eps, 1.28) : std::pow(eps, 2.65);
  vr = 0.5 * (a - 0.06 * re + std::sqrt(0.0036 * re * re + 0.12 * re * (2 * b - a) + a * a));
  const double rs = re / vr, cd = std::pow(0.63 + 4.8 / std::sqrt(rs), 2);
  return 0.75 * eps * cd * rs / vr * (1 - eps);
}

TEST(DragLaws, SyamlalOBrienMatchesThePublishedFormula) {
  const DragLaw so;
  for (double eps : {0.4, 0.6, 0.85, 0.9, 0.99})
    for (double re : {0.01, 1.0, 10.0, 100.0, 1000.0}) {
      double vr = 0;
      const double beta = syamlal_obrien_reference(eps, re, vr);
      EXPECT_NEAR(beta_scaled(so, eps, re) / beta, 1.0, 1e-12) << "eps " << eps << " Re " << re;
      EXPECT_NEAR(shoal::drag::syamlal_obrien_vr(eps, re) / vr, 1.0, 1e-12) << "eps " << eps << " Re " << re;
    }
  // and the formula gives the values quoted for it (beta d^2 / mu to 5 digits)
  double vr = 0;
  EXPECT_NEAR(syamlal_obrien_reference(0.4, 1, vr), 78.384, 1e-3);
  EXPECT_NEAR(vr, 0.10457, 1e-5);
  EXPECT_NEAR(syamlal_obrien_reference(0.9, 10, vr), 4.9982, 1e-4);
  EXPECT_NEAR(vr, 0.69732, 1e-5);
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
  // d = 1 mm, rho_s = 2500, water: Ar = 14715 and, from C_D Re^2 = 4 Ar / 3 with Dalla Valle's
  // C_D = (0.63 + 4.8 / sqrt(Re))^2 (Dalla Valle 1948, "Micromeritics"), Re_t ~ 134, v_t ~ 0.134 m/s.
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
