// Uniform Cartesian grid of the fluid phase and the kind of each of its six faces.
//
// Layout (staggered, MAC): pressure, volume fraction and every scalar live at
// cell centres; velocity component d lives on the faces normal to d. Cell
// (i, j, k) spans [lo + i h, lo + (i+1) h) per axis; face i of axis d is the
// low face of cell i along d, at lo_d + i h_d.
#pragma once

#include <array>
#include <string>

namespace shoal::cfd {

/// What a domain face does to the fluid.
///  wall      no-slip, impermeable; `velocity` is the wall's own (tangential) velocity
///  slip      free-slip, impermeable (zero shear)
///  inflow    prescribed velocity `velocity` (normal component enters the domain)
///  outlet    pressure outlet: dynamic pressure 0, zero-gradient velocity
///  periodic  wraps to the opposite face (both faces of the axis must say so)
enum class FaceKind : int { wall = 0, slip = 1, inflow = 2, outlet = 3, periodic = 4 };

struct FaceBC {
  FaceKind kind = FaceKind::wall;
  std::array<double, 3> velocity{};
};

/// Face order everywhere: x_lo, x_hi, y_lo, y_hi, z_lo, z_hi.
inline const char* face_name(int face) {
  static const char* names[6] = {"x_lo", "x_hi", "y_lo", "y_hi", "z_lo", "z_hi"};
  return names[face];
}
FaceKind parse_face_kind(const std::string& word);  // throws on an unknown word
const char* face_kind_name(FaceKind kind);

struct Grid {
  std::array<int, 3> n{1, 1, 1};
  std::array<double, 3> lo{}, h{1, 1, 1};
  std::array<FaceBC, 6> bc{};

  bool periodic(int axis) const { return bc[2 * axis].kind == FaceKind::periodic; }
  long cells() const { return long(n[0]) * n[1] * n[2]; }
  double cell_volume() const { return h[0] * h[1] * h[2]; }
  /// Throws std::invalid_argument("shoal::cfd: ...") on an inconsistent grid.
  void validate() const;
};

/// Ghost layers around every staggered array (two: the MUSCL stencil reaches
/// two samples upwind).
constexpr int ghost = 2;

}  // namespace shoal::cfd
