#include "cfd/grid.hpp"

#include <cmath>
#include <stdexcept>

namespace shoal::cfd {

FaceKind parse_face_kind(const std::string& word) {
  if (word == "wall" || word == "no_slip") return FaceKind::wall;
  if (word == "slip" || word == "free_slip") return FaceKind::slip;
  if (word == "inflow") return FaceKind::inflow;
  if (word == "outlet" || word == "pressure_outlet") return FaceKind::outlet;
  if (word == "periodic") return FaceKind::periodic;
  throw std::invalid_argument("shoal::cfd: unknown boundary kind '" + word +
                              "' (expected wall, slip, inflow, outlet or periodic)");
}

const char* face_kind_name(FaceKind kind) {
  switch (kind) {
    case FaceKind::wall: return "wall";
    case FaceKind::slip: return "slip";
    case FaceKind::inflow: return "inflow";
    case FaceKind::outlet: return "outlet";
    case FaceKind::periodic: return "periodic";
  }
  return "?";
}

void Grid::validate() const {
  for (int d = 0; d < 3; ++d) {
    if (n[d] < 1) throw std::invalid_argument("shoal::cfd: grid needs at least one cell per axis");
    if (!(h[d] > 0) || !std::isfinite(h[d]))
      throw std::invalid_argument("shoal::cfd: grid spacing must be positive");
    const bool lo_periodic = bc[2 * d].kind == FaceKind::periodic;
    const bool hi_periodic = bc[2 * d + 1].kind == FaceKind::periodic;
    if (lo_periodic != hi_periodic)
      throw std::invalid_argument(std::string("shoal::cfd: ") + face_name(2 * d) + " and " +
                                  face_name(2 * d + 1) + " must both be periodic or neither");
    // Red-black Gauss-Seidel needs a consistent colouring across the wrap.
    if (lo_periodic && n[d] > 1 && n[d] % 2 != 0)
      throw std::invalid_argument(std::string("shoal::cfd: a periodic axis needs an even cell count (axis ") +
                                  "xyz"[d] + ")");
    if (!lo_periodic && n[d] < 2)
      throw std::invalid_argument(std::string("shoal::cfd: a bounded axis needs at least two cells (axis ") +
                                  "xyz"[d] + "); make a one-cell axis periodic");
  }
}

}  // namespace shoal::cfd
