// The only file in shoal that looks at KOKKOS_VERSION. Everything else calls
// shoal::sqrt, shoal::min, ... so the same source builds against Kokkos 3.4
// (math only in Kokkos::Experimental) and 4.x (Experimental math removed in 4.3).
#pragma once

#include <Kokkos_Core.hpp>

#include <cstdio>
#include <cstdlib>
#include <string>

#if KOKKOS_VERSION >= 30700
#define SHOAL_KOKKOS_MATH_NS Kokkos
#else
#define SHOAL_KOKKOS_MATH_NS Kokkos::Experimental
#endif

namespace shoal {

KOKKOS_INLINE_FUNCTION double sqrt(double x) { return SHOAL_KOKKOS_MATH_NS::sqrt(x); }
KOKKOS_INLINE_FUNCTION double cbrt(double x) { return SHOAL_KOKKOS_MATH_NS::cbrt(x); }
KOKKOS_INLINE_FUNCTION double pow(double x, double y) { return SHOAL_KOKKOS_MATH_NS::pow(x, y); }
KOKKOS_INLINE_FUNCTION double exp(double x) { return SHOAL_KOKKOS_MATH_NS::exp(x); }
KOKKOS_INLINE_FUNCTION double log(double x) { return SHOAL_KOKKOS_MATH_NS::log(x); }
KOKKOS_INLINE_FUNCTION double log10(double x) { return SHOAL_KOKKOS_MATH_NS::log10(x); }
KOKKOS_INLINE_FUNCTION double floor(double x) { return SHOAL_KOKKOS_MATH_NS::floor(x); }
KOKKOS_INLINE_FUNCTION double ceil(double x) { return SHOAL_KOKKOS_MATH_NS::ceil(x); }
KOKKOS_INLINE_FUNCTION double fabs(double x) { return x < 0 ? -x : x; }
template <class T>
KOKKOS_INLINE_FUNCTION T min(T a, T b) { return b < a ? b : a; }
template <class T>
KOKKOS_INLINE_FUNCTION T max(T a, T b) { return a < b ? b : a; }
template <class T>
KOKKOS_INLINE_FUNCTION T clamp(T x, T lo, T hi) { return x < lo ? lo : (hi < x ? hi : x); }

constexpr double pi = 3.14159265358979323846;

/// Fence an execution-space instance; Kokkos 3.4 has no labelled fence.
template <class ExecSpace>
inline void fence(const ExecSpace& space, const char* label) {
#if KOKKOS_VERSION >= 30600
  space.fence(label);
#else
  (void)label;
  space.fence();
#endif
}

/// Human-readable Kokkos version, e.g. "3.4.01".
inline std::string kokkos_version_string() {
  const int v = KOKKOS_VERSION;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%d.%d.%02d", v / 10000, (v / 100) % 100, v % 100);
  return buf;
}

}  // namespace shoal

// Expands MACRO(space) once for every enabled execution space, so templates
// can be instantiated for (and tests run on) each backend without #ifdefs
// outside this file.
#ifdef KOKKOS_ENABLE_SERIAL
#define SHOAL_IF_SERIAL(MACRO) MACRO(Kokkos::Serial)
#else
#define SHOAL_IF_SERIAL(MACRO)
#endif
#ifdef KOKKOS_ENABLE_OPENMP
#define SHOAL_IF_OPENMP(MACRO) MACRO(Kokkos::OpenMP)
#else
#define SHOAL_IF_OPENMP(MACRO)
#endif
#ifdef KOKKOS_ENABLE_CUDA
#define SHOAL_IF_CUDA(MACRO) MACRO(Kokkos::Cuda)
#else
#define SHOAL_IF_CUDA(MACRO)
#endif
#ifdef KOKKOS_ENABLE_HIP
#if KOKKOS_VERSION >= 40000
#define SHOAL_IF_HIP(MACRO) MACRO(Kokkos::HIP)
#else
#define SHOAL_IF_HIP(MACRO) MACRO(Kokkos::Experimental::HIP)
#endif
#else
#define SHOAL_IF_HIP(MACRO)
#endif
#define SHOAL_FOR_EACH_EXEC_SPACE(MACRO) \
  SHOAL_IF_SERIAL(MACRO) SHOAL_IF_OPENMP(MACRO) SHOAL_IF_CUDA(MACRO) SHOAL_IF_HIP(MACRO)

namespace shoal {
/// Names of the enabled backends, e.g. "OpenMP, Serial".
inline std::string enabled_backends() {
  std::string s;
#define SHOAL_APPEND_NAME(SPACE) s += (s.empty() ? "" : ", ") + std::string(SPACE::name());
  SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_APPEND_NAME)
#undef SHOAL_APPEND_NAME
  return s;
}
}  // namespace shoal

namespace shoal {
/// Initialises Kokkos with `threads` host threads (<= 0: Kokkos' default).
/// OpenMP placement defaults are set first (Kokkos warns without them); a
/// user's own OMP_PROC_BIND / OMP_PLACES win.
inline void initialize_kokkos(int threads) {
  setenv("OMP_PROC_BIND", "spread", 0);
  setenv("OMP_PLACES", "threads", 0);
#if KOKKOS_VERSION >= 30700
  Kokkos::InitializationSettings settings;
  if (threads > 0) settings.set_num_threads(threads);
  Kokkos::initialize(settings);
#else
  Kokkos::InitArguments args;
  args.num_threads = threads > 0 ? threads : -1;
  Kokkos::initialize(args);
#endif
}
}  // namespace shoal
