// Small 3-vector for device code: value type, no allocation.
#pragma once

#include "kokkos_compat.hpp"

namespace shoal {

struct Vec3 {
  double x = 0, y = 0, z = 0;
  KOKKOS_INLINE_FUNCTION Vec3() = default;
  KOKKOS_INLINE_FUNCTION Vec3(double a, double b, double c) : x(a), y(b), z(c) {}
  KOKKOS_INLINE_FUNCTION double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  KOKKOS_INLINE_FUNCTION Vec3& operator+=(const Vec3& o) { x += o.x; y += o.y; z += o.z; return *this; }
  KOKKOS_INLINE_FUNCTION Vec3& operator-=(const Vec3& o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
  KOKKOS_INLINE_FUNCTION Vec3& operator*=(double s) { x *= s; y *= s; z *= s; return *this; }
};

KOKKOS_INLINE_FUNCTION Vec3 operator+(const Vec3& a, const Vec3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
KOKKOS_INLINE_FUNCTION Vec3 operator-(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
KOKKOS_INLINE_FUNCTION Vec3 operator-(const Vec3& a) { return {-a.x, -a.y, -a.z}; }
KOKKOS_INLINE_FUNCTION Vec3 operator*(double s, const Vec3& a) { return {s * a.x, s * a.y, s * a.z}; }
KOKKOS_INLINE_FUNCTION Vec3 operator*(const Vec3& a, double s) { return {s * a.x, s * a.y, s * a.z}; }
KOKKOS_INLINE_FUNCTION double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
KOKKOS_INLINE_FUNCTION Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
KOKKOS_INLINE_FUNCTION double norm2(const Vec3& a) { return dot(a, a); }
KOKKOS_INLINE_FUNCTION double norm(const Vec3& a) { return shoal::sqrt(dot(a, a)); }

}  // namespace shoal
