#include "cfd/poisson.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "cfd/blas1.hpp"
#include "cfd/cell_loop.hpp"
#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"

namespace shoal::cfd {

namespace {

template <class Field>
struct Stencil {
  Field bx, by, bz, diag;
  int n0, n1, n2;
  bool p0, p1, p2;

  /// sum over faces of beta_f x_nb(f), neighbour 0 outside a non-periodic boundary
  /// KInterior: the caller guarantees 0 < k < n2 - 1 (no k-boundary tests: the
  /// interior of a row then vectorises).
  template <bool KInterior = false>
  KOKKOS_FORCEINLINE_FUNCTION double neighbours(const Field& x, int i, int j, int k) const {
    double s = 0;
    if (i > 0) s += bx(i, j, k) * x(i - 1, j, k);
    else if (p0) s += bx(i, j, k) * x(n0 - 1, j, k);
    if (i < n0 - 1) s += bx(i + 1, j, k) * x(i + 1, j, k);
    else if (p0) s += bx(i + 1, j, k) * x(0, j, k);
    if (j > 0) s += by(i, j, k) * x(i, j - 1, k);
    else if (p1) s += by(i, j, k) * x(i, n1 - 1, k);
    if (j < n1 - 1) s += by(i, j + 1, k) * x(i, j + 1, k);
    else if (p1) s += by(i, j + 1, k) * x(i, 0, k);
    if (KInterior || k > 0) s += bz(i, j, k) * x(i, j, k - 1);
    else if (p2) s += bz(i, j, k) * x(i, j, n2 - 1);
    if (KInterior || k < n2 - 1) s += bz(i, j, k + 1) * x(i, j, k + 1);
    else if (p2) s += bz(i, j, k + 1) * x(i, j, 0);
    return s;
  }

  /// Gauss-Seidel (SOR) update of one cell. first: x is all zero (only b counts);
  /// second: x is zero on this colour (the old value is 0). A cell with no
  /// coupling (diagonal 0) is left alone (set to 0 from a zero guess).
  template <bool KInterior = false>
  KOKKOS_FORCEINLINE_FUNCTION void gauss_seidel(const Field& x, const Field& b, int i, int j, int k, double omega,
                                                bool first, bool second) const {
    const double d = diag(i, j, k);
    if (!(d > 0)) {
      if (first || second) x(i, j, k) = 0;
      return;
    }
    if (first) {
      x(i, j, k) = omega * b(i, j, k) / d;
    } else {
      const double old = second ? 0.0 : x(i, j, k);
      x(i, j, k) = old + omega * ((b(i, j, k) + neighbours<KInterior>(x, i, j, k)) / d - old);
    }
  }

  /// f(k, interior) for k = k0, k0 + 2, ... < n2, where interior (a std::integral_constant)
  /// says 0 < k < n2 - 1: the row's two end cells apart, its interior without k tests.
  /// (host backends only: f is a host lambda)
  template <class F>
  inline void strided_row(int k0, const F& f) const {
    int k = k0;
    if (k == 0 && n2 > 0) {
      f(0, std::false_type{});
      k = 2;
    }
    for (; k < n2 - 1; k += 2) f(k, std::true_type{});
    if (k == n2 - 1) f(k, std::false_type{});
  }

  /// gauss_seidel on the cells of one colour in row (i, j), as strided_row (host backends).
  inline void gauss_seidel_row(const Field& x, const Field& b, int i, int j, int color, double omega, bool first,
                               bool second) const {
    strided_row((i + j + color) & 1, [&](int k, auto interior) {
      gauss_seidel<decltype(interior)::value>(x, b, i, j, k, omega, first, second);
    });
  }
};

template <class Level, class Field>
Stencil<Field> stencil_of(const Level& L, const std::array<bool, 3>& periodic) {
  return Stencil<Field>{L.bx, L.by, L.bz, L.diag, L.n[0], L.n[1], L.n[2],
                        periodic[0] && L.n[0] > 1, periodic[1] && L.n[1] > 1, periodic[2] && L.n[2] > 1};
}

}  // namespace

template <class ExecSpace>
PoissonSolver<ExecSpace>::PoissonSolver(ExecSpace space, std::array<int, 3> n, std::array<double, 3> h,
                                        std::array<bool, 3> periodic, PoissonSettings settings)
    : space_(space), h_(h), periodic_(periodic), settings_(settings) {
  for (int d = 0; d < 3; ++d)
    if (periodic[d] && n[d] > 1 && n[d] % 2)
      throw std::invalid_argument("shoal::cfd: periodic Poisson axes need an even cell count");
  std::array<double, 3> hl = h;
  std::array<int, 3> nl = n;
  while (true) {
    Level L;
    L.n = nl;
    const std::string tag = "shoal::cfd::poisson::L" + std::to_string(levels_.size());
    L.bx = Field(tag + "::bx", nl[0] + 1, nl[1], nl[2]);
    L.by = Field(tag + "::by", nl[0], nl[1] + 1, nl[2]);
    L.bz = Field(tag + "::bz", nl[0], nl[1], nl[2] + 1);
    L.diag = Field(tag + "::diag", nl[0], nl[1], nl[2]);
    L.r = Field(tag + "::r", nl[0], nl[1], nl[2]);
    if (!levels_.empty()) {
      L.x = Field(tag + "::x", nl[0], nl[1], nl[2]);
      L.b = Field(tag + "::b", nl[0], nl[1], nl[2]);
    }
    // Which axes to coarsen: even counts, spacing within 1.5x of the finest eligible.
    // A periodic axis must stay even (or become one cell): red-black colouring across the wrap.
    auto eligible = [&](int d) {
      if (nl[d] < 2 || nl[d] % 2) return false;
      return !periodic[d] || (nl[d] / 2) % 2 == 0 || nl[d] / 2 == 1;
    };
    double hmin = 1e300;
    bool any = false;
    for (int d = 0; d < 3; ++d)
      if (eligible(d)) {
        hmin = std::min(hmin, hl[d]);
        any = true;
      }
    const long cells = long(nl[0]) * nl[1] * nl[2];
    const bool hierarchy = settings_.multigrid && settings_.backend == PoissonBackend::multigrid;
    if (!hierarchy || !any || cells <= 8) {
      levels_.push_back(L);
      break;
    }
    for (int d = 0; d < 3; ++d)
      if (eligible(d) && hl[d] <= 1.5 * hmin) L.factor[d] = 2;
    L.t = Field(tag + "::t", nl[0], nl[1], nl[2] / L.factor[2]);
    levels_.push_back(L);
    for (int d = 0; d < 3; ++d) {
      nl[d] /= L.factor[d];
      hl[d] *= L.factor[d];
    }
  }
  r_ = Field("shoal::cfd::cg::r", n[0], n[1], n[2]);
  z_ = Field("shoal::cfd::cg::z", n[0], n[1], n[2]);
  p_ = Field("shoal::cfd::cg::p", n[0], n[1], n[2]);
  q_ = Field("shoal::cfd::cg::q", n[0], n[1], n[2]);
}

template <class ExecSpace>
typename PoissonSolver<ExecSpace>::Field PoissonSolver<ExecSpace>::coefficient(int axis) const {
  return axis == 0 ? levels_[0].bx : axis == 1 ? levels_[0].by : levels_[0].bz;
}

template <class ExecSpace>
void PoissonSolver<ExecSpace>::update_coefficients() {
  using MD = Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>;
  for (std::size_t l = 0; l < levels_.size(); ++l) {
    Level& L = levels_[l];
    if (l > 0) {
      // Coarse face = mean of the fine faces it covers, rescaled by (h_fine / h_coarse)^2.
      const Level& F = levels_[l - 1];
      const int f0 = F.factor[0], f1 = F.factor[1], f2 = F.factor[2];
      for (int axis = 0; axis < 3; ++axis) {
        Field cb = axis == 0 ? L.bx : axis == 1 ? L.by : L.bz;
        Field fb = axis == 0 ? F.bx : axis == 1 ? F.by : F.bz;
        const int fa = F.factor[axis];
        const double scale = 1.0 / (double(fa) * fa);
        const int e0 = axis == 0 ? 1 : f0, e1 = axis == 1 ? 1 : f1, e2 = axis == 2 ? 1 : f2;
        const int s0 = f0, s1 = f1, s2 = f2;
        const double inv_count = 1.0 / (e0 * e1 * e2);
        Kokkos::parallel_for(
            "shoal::cfd::poisson::coarsen_coefficients",
            MD(space_, {0, 0, 0}, {int(cb.extent(0)), int(cb.extent(1)), int(cb.extent(2))}),
            KOKKOS_LAMBDA(const int I, const int J, const int K) {
              double sum = 0;
              for (int a = 0; a < e0; ++a)
                for (int b = 0; b < e1; ++b)
                  for (int c = 0; c < e2; ++c) sum += fb(I * s0 + a, J * s1 + b, K * s2 + c);
              cb(I, J, K) = sum * inv_count * scale;
            });
      }
    }
    // A periodic axis with a single cell carries no coupling.
    for (int axis = 0; axis < 3; ++axis)
      if (periodic_[axis] && L.n[axis] == 1) Kokkos::deep_copy(space_, axis == 0 ? L.bx : axis == 1 ? L.by : L.bz, 0.0);
    Field bx = L.bx, by = L.by, bz = L.bz, diag = L.diag;
    Kokkos::parallel_for(
        "shoal::cfd::poisson::diagonal", MD(space_, {0, 0, 0}, {L.n[0], L.n[1], L.n[2]}),
        KOKKOS_LAMBDA(const int i, const int j, const int k) {
          diag(i, j, k) = bx(i, j, k) + bx(i + 1, j, k) + by(i, j, k) + by(i, j + 1, k) + bz(i, j, k) +
                          bz(i, j, k + 1);
        });
  }
  // Singular unless some non-periodic boundary face is Dirichlet (beta > 0).
  const Level& L = levels_[0];
  double boundary = 0;
  for (int axis = 0; axis < 3; ++axis) {
    if (periodic_[axis]) continue;
    Field b = axis == 0 ? L.bx : axis == 1 ? L.by : L.bz;
    const int n = L.n[axis];
    const int m0 = axis == 0 ? 1 : L.n[0], m1 = axis == 1 ? 1 : L.n[1], m2 = axis == 2 ? 1 : L.n[2];
    double part = 0;
    Kokkos::parallel_reduce(
        "shoal::cfd::poisson::boundary_sum", MD(space_, {0, 0, 0}, {m0, m1, m2}),
        KOKKOS_LAMBDA(const int i, const int j, const int k, double& acc) {
          const int hi0 = axis == 0 ? n : i, hi1 = axis == 1 ? n : j, hi2 = axis == 2 ? n : k;
          acc += b(i, j, k) + b(hi0, hi1, hi2);
        },
        part);
    boundary += part;
  }
  singular_ = !(parallel::grid_world().sum(boundary) > 0);  // one decision: remove_mean is a global sum
  if (settings_.backend != PoissonBackend::multigrid) {
    if (!hypre_)
      hypre_ = std::make_unique<HyprePoisson>(
          L.n, periodic_,
          settings_.backend == PoissonBackend::hypre_smg ? HyprePoisson::Preconditioner::smg
                                                         : HyprePoisson::Preconditioner::pfmg,
          settings_.tolerance, settings_.max_iterations);
    space_.fence();
    const auto bx = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), L.bx);
    const auto by = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), L.by);
    const auto bz = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), L.bz);
    hypre_->set_coefficients(bx.data(), by.data(), bz.data(), singular_);
  }
}

template <class ExecSpace>
PoissonResult PoissonSolver<ExecSpace>::solve_hypre(Field x, Field b) {
  space_.fence();
  const auto xh = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), x);
  const auto bh = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), b);
  const HypreResult r = hypre_->solve(xh.data(), bh.data());
  Kokkos::deep_copy(x, xh);
  PoissonResult result;
  result.iterations = r.iterations;
  result.relative_residual = r.relative_residual;
  result.converged = r.relative_residual <= settings_.tolerance;
  return result;
}

template <class ExecSpace>
void PoissonSolver<ExecSpace>::apply(const Field& x, const Field& y) const {
  const Level& L = levels_[0];
  const auto st = stencil_of<Level, Field>(L, periodic_);
  for_cells(
      "shoal::cfd::poisson::apply", space_, L.n[0], L.n[1], L.n[2],
      KOKKOS_LAMBDA(const int i, const int j, const int k) {
        y(i, j, k) = st.diag(i, j, k) * x(i, j, k) - st.neighbours(x, i, j, k);
      });
}

template <class ExecSpace>
double PoissonSolver<ExecSpace>::apply_dot(const Field& x, const Field& y) const {
  // y = A x and x . y in one pass (the CG step length needs both).
  const Level& L = levels_[0];
  const auto st = stencil_of<Level, Field>(L, periodic_);
  if constexpr (runs_on_host<ExecSpace>()) {
    // One (i, j) row per work item; the row's interior without k-boundary tests, as a
    // SIMD loop (the reduction's order differs from the device path's: round-off).
    const int n2 = L.n[2];
    return reduce_rows(
        "shoal::cfd::poisson::apply_dot_rows", space_, L.n[0], L.n[1], long(L.n[0]) * L.n[1] * n2, [=](const int i, const int j, double& row) {
          double line = 0;
          auto edge = [&](int k) {
            const double v = st.diag(i, j, k) * x(i, j, k) - st.neighbours(x, i, j, k);
            y(i, j, k) = v;
            line += v * x(i, j, k);
          };
          edge(0);
#ifdef _OPENMP
#pragma omp simd reduction(+ : line)
#endif
          for (int k = 1; k < n2 - 1; ++k) {
            const double v = st.diag(i, j, k) * x(i, j, k) - st.template neighbours<true>(x, i, j, k);
            y(i, j, k) = v;
            line += v * x(i, j, k);
          }
          if (n2 > 1) edge(n2 - 1);
          row += line;
        });
  }
  return reduce_cells(
      "shoal::cfd::poisson::apply_dot", space_, L.n[0], L.n[1], L.n[2],
      KOKKOS_LAMBDA(const int i, const int j, const int k, double& acc) {
        const double v = st.diag(i, j, k) * x(i, j, k) - st.neighbours(x, i, j, k);
        y(i, j, k) = v;
        acc += v * x(i, j, k);
      });
}

template <class ExecSpace>
double PoissonSolver<ExecSpace>::update_solution(double alpha, const Field& p, const Field& q, const Field& x,
                                                 const Field& r) const {
  // x += alpha p, r -= alpha q and |r|^2 in one pass.
  const Flat fp(p.data(), p.size()), fq(q.data(), q.size()), fx(x.data(), x.size()), fr(r.data(), r.size());
  double sum = 0;
  Kokkos::parallel_reduce(
      "shoal::cfd::poisson::update_solution", Kokkos::RangePolicy<ExecSpace>(space_, 0, fr.extent(0)),
      KOKKOS_LAMBDA(const int i, double& acc) {
        fx(i) += alpha * fp(i);
        const double v = fr(i) - alpha * fq(i);
        fr(i) = v;
        acc += v * v;
      },
      sum);
  return sum;
}

template <class ExecSpace>
double PoissonSolver<ExecSpace>::update_residual_and_sweep(double alpha, const Field& q, const Field& r,
                                                           const Field& z) {
  // r -= alpha q fused with the zero-guess first red-black sweep of the fine level on
  // M z = r: each pass updates r on its own colour first (the black pass reads only
  // z of red neighbours, never r of them). Returns |r|^2 of the updated r.
  const Level& L = levels_[0];
  const auto st = stencil_of<Level, Field>(L, periodic_);
  const int n2 = L.n[2];
  const int half2 = (n2 + 1) / 2;
  const double omega = settings_.relaxation;
  double rr = 0;
  for (int color = 0; color < 2; ++color) {
    const bool first = color == 0;
    if constexpr (runs_on_host<ExecSpace>()) {
      if (settings_.fused_transfers) {
        // One (i, j) row per work item, the colour as a strided loop (as in smooth()).
        rr += reduce_rows(
            "shoal::cfd::poisson::update_residual_sweep_rows", space_, L.n[0], L.n[1], long(L.n[0]) * L.n[1] * half2,
            [=](const int i, const int j, double& line) {
              st.strided_row((i + j + color) & 1, [&](int k, auto interior) {
                const double v = r(i, j, k) - alpha * q(i, j, k);
                r(i, j, k) = v;
                line += v * v;
                st.template gauss_seidel<decltype(interior)::value>(z, r, i, j, k, omega, first, !first);
              });
            });
        continue;
      }
    }
    rr += reduce_cells(
        "shoal::cfd::poisson::update_residual_sweep", space_, L.n[0], L.n[1], half2,
        KOKKOS_LAMBDA(const int i, const int j, const int kk, double& acc) {
          const int k = 2 * kk + ((i + j + color) & 1);
          if (k >= n2) return;
          const double v = r(i, j, k) - alpha * q(i, j, k);
          r(i, j, k) = v;
          acc += v * v;
          st.gauss_seidel(z, r, i, j, k, omega, first, !first);
        });
  }
  return rr;
}

template <class ExecSpace>
void PoissonSolver<ExecSpace>::update_direction(double alpha, double beta, const Field& x, const Field& z,
                                                const Field& p) const {
  // x += alpha p with the old p, then p = z + beta p, in one pass.
  const Flat fp(p.data(), p.size()), fz(z.data(), z.size()), fx(x.data(), x.size());
  Kokkos::parallel_for(
      "shoal::cfd::poisson::update_direction", Kokkos::RangePolicy<ExecSpace>(space_, 0, fp.extent(0)),
      KOKKOS_LAMBDA(const int i) {
        const double pi = fp(i);
        fx(i) += alpha * pi;
        fp(i) = fz(i) + beta * pi;
      });
}

template <class ExecSpace>
bool PoissonSolver<ExecSpace>::az_from_residual() const {
  return settings_.carried_product && settings_.multigrid && settings_.relaxation == 1.0 && settings_.pre_smooth > 0 && settings_.post_smooth > 0 &&
         levels_.size() > 1;
}

template <class ExecSpace>
double PoissonSolver<ExecSpace>::update_direction_product(double alpha, double beta, bool first, const Field& x,
                                                          const Field& z, const Field& r, const Field& p,
                                                          const Field& q) const {
  // The post-smoothing of the V-cycle (M z = r) ends with an omega = 1 pass over the red
  // cells (i + j + k even), so there  diag z - sum beta z_nb = r  exactly (round-off): A z
  // needs the stencil on the black cells only, and A p = A z + beta A p_old by linearity.
  const Level& L = levels_[0];
  const auto st = stencil_of<Level, Field>(L, periodic_);
  const int n2 = L.n[2];
  // Host backends: one (i, j) row per work item, the colours as two strided loops; the
  // per-cell generic path (what a GPU runs) with fused_transfers = false, for the tests.
  if constexpr (runs_on_host<ExecSpace>()) {
    if (settings_.fused_transfers) {
      return reduce_rows(
          "shoal::cfd::poisson::update_direction_product_rows", space_, L.n[0], L.n[1], long(L.n[0]) * L.n[1] * n2,
          [=](const int i, const int j, double& row) {
            if (first) {
              for (int k = 0; k < n2; ++k) p(i, j, k) = z(i, j, k);
            } else {
#ifdef _OPENMP
#pragma omp simd
#endif
              for (int k = 0; k < n2; ++k) {
                const double pk = p(i, j, k);
                x(i, j, k) += alpha * pk;
                p(i, j, k) = z(i, j, k) + beta * pk;
              }
            }
            const int red = (i + j) & 1;  // first red k of the row
            double line = 0;
            for (int k = red; k < n2; k += 2) {
              const double az = st.diag(i, j, k) > 0 ? r(i, j, k) : 0.0;
              const double v = first ? az : az + beta * q(i, j, k);
              q(i, j, k) = v;
              line += v * p(i, j, k);
            }
            for (int k = 1 - red; k < n2; k += 2) {
              const double az = st.diag(i, j, k) * z(i, j, k) - st.neighbours(z, i, j, k);
              const double v = first ? az : az + beta * q(i, j, k);
              q(i, j, k) = v;
              line += v * p(i, j, k);
            }
            row += line;
          });
    }
  }
  return reduce_cells(
      "shoal::cfd::poisson::update_direction_product", space_, L.n[0], L.n[1], n2,
      KOKKOS_LAMBDA(const int i, const int j, const int k, double& acc) {
        double pk = z(i, j, k);
        if (!first) {
          const double old = p(i, j, k);
          x(i, j, k) += alpha * old;
          pk += beta * old;
        }
        p(i, j, k) = pk;
        const double az = ((i + j + k) & 1) ? st.diag(i, j, k) * z(i, j, k) - st.neighbours(z, i, j, k)
                                            : (st.diag(i, j, k) > 0 ? r(i, j, k) : 0.0);
        const double v = first ? az : az + beta * q(i, j, k);
        q(i, j, k) = v;
        acc += v * pk;
      });
}

template <class ExecSpace>
void PoissonSolver<ExecSpace>::residual(int l, const Field& x, const Field& b, const Field& r, int only_color) const {
  const Level& L = levels_[l];
  const auto st = stencil_of<Level, Field>(L, periodic_);
  for_cells(
      "shoal::cfd::poisson::residual", space_, L.n[0], L.n[1], L.n[2],
      KOKKOS_LAMBDA(const int i, const int j, const int k) {
        // Right after an exact (omega = 1) Gauss-Seidel pass over one colour its residual is zero.
        if (only_color >= 0 && ((i + j + k + only_color) & 1)) {
          r(i, j, k) = 0;
          return;
        }
        r(i, j, k) = b(i, j, k) - (st.diag(i, j, k) * x(i, j, k) - st.neighbours(x, i, j, k));
      });
}

template <class ExecSpace>
double PoissonSolver<ExecSpace>::smooth(int l, const Field& x, const Field& b, int sweeps, bool red_first,
                                        bool zero_guess, const Field& dot_with) {
  const Level& L = levels_[l];
  const auto st = stencil_of<Level, Field>(L, periodic_);
  const int n2 = L.n[2];
  const int half2 = (n2 + 1) / 2;
  const double omega = settings_.relaxation;
  double dot = 0;
  for (int s = 0; s < sweeps; ++s) {
    for (int pass = 0; pass < 2; ++pass) {
      const int color = (red_first ? pass : 1 - pass);
      if (dot_with.data() && s == sweeps - 1 && pass == 1) {
        // The last pass also returns dot_with . x over every cell.
        if constexpr (runs_on_host<ExecSpace>()) {
          // One (i, j) row per work item: the row's pass, then its dot as a contiguous
          // (vectorised) loop over the row just written, still in cache.
          if (settings_.fused_transfers) {
            dot = reduce_rows(
                "shoal::cfd::poisson::gauss_seidel_dot_rows", space_, L.n[0], L.n[1], long(L.n[0]) * L.n[1] * half2,
                [=](const int i, const int j, double& row) {
                  st.gauss_seidel_row(x, b, i, j, color, omega, false, false);
                  double line = 0;
#ifdef _OPENMP
#pragma omp simd reduction(+ : line)
#endif
                  for (int k = 0; k < n2; ++k) line += dot_with(i, j, k) * x(i, j, k);
                  row += line;
                });
            continue;
          }
        }
        // A cell pair (2 kk, 2 kk + 1) holds one cell of each colour, the other one already final.
        dot = reduce_cells(
            "shoal::cfd::poisson::gauss_seidel_dot", space_, L.n[0], L.n[1], half2,
            KOKKOS_LAMBDA(const int i, const int j, const int kk, double& acc) {
              const int k = 2 * kk + ((i + j + color) & 1);
              if (k < n2) st.gauss_seidel(x, b, i, j, k, omega, false, false);
              const int k0 = 2 * kk;
              acc += dot_with(i, j, k0) * x(i, j, k0);
              if (k0 + 1 < n2) acc += dot_with(i, j, k0 + 1) * x(i, j, k0 + 1);
            });
        continue;
      }
      // From a zero guess the first colour sees zero neighbours and no old value,
      // the second only neighbours of the first colour: x need not be cleared first.
      const bool first = zero_guess && s == 0 && pass == 0;
      const bool second = zero_guess && s == 0 && pass == 1;
      if constexpr (runs_on_host<ExecSpace>()) {
        if (settings_.fused_transfers) {
          // One (i, j) row per work item, the colour's cells as a strided loop (the same
          // row loop as the dot pass above: perf/poisson's unit sweep is this pass).
          const int n1 = L.n[1];
          for_rows(
              "shoal::cfd::poisson::gauss_seidel_rows", space_, L.n[0] * n1, long(L.n[0]) * n1 * half2,
              [=](const int row) {
                const int i = row / n1, j = row - (row / n1) * n1;
                st.gauss_seidel_row(x, b, i, j, color, omega, first, second);
              });
          continue;
        }
      }
      for_cells(
          "shoal::cfd::poisson::gauss_seidel", space_, L.n[0], L.n[1], half2,
          KOKKOS_LAMBDA(const int i, const int j, const int kk) {
            const int k = 2 * kk + ((i + j + color) & 1);
            if (k < n2) st.gauss_seidel(x, b, i, j, k, omega, first, second);
          });
    }
  }
  return dot;
}

template <class ExecSpace>
void PoissonSolver<ExecSpace>::smooth_once(const Field& x, const Field& b) {
  smooth(0, x, b, 1, true, false);
}

namespace {
/// Trilinear weights of fine cell i from the coarse cells along one axis.
KOKKOS_INLINE_FUNCTION void prolong_axis(int i, int factor, int ncoarse, bool periodic, int& c0, int& c1,
                                         double& w0, double& w1) {
  if (factor == 1) {
    c0 = c1 = i;
    w0 = 1;
    w1 = 0;
    return;
  }
  c0 = i / 2;
  c1 = (i % 2 == 0) ? c0 - 1 : c0 + 1;
  w0 = 0.75;
  w1 = 0.25;
  if (c1 < 0 || c1 >= ncoarse) {
    if (periodic) c1 = (c1 + ncoarse) % ncoarse;
    else {  // zero-gradient beyond a boundary
      c1 = c0;
    }
  }
}
}  // namespace

namespace {
/// Restriction along one axis as the transpose of prolong_axis (scaled by 1/2 per
/// coarsened axis), so the V-cycle is a symmetric preconditioner: coarse cell I
/// gathers fine cells 2I-1 .. 2I+2 with weights 1/8, 3/8, 3/8, 1/8; a fine cell
/// beyond a wall folds onto its mirror (the zero-gradient prolongation).
KOKKOS_INLINE_FUNCTION int restrict_axis(int I, int factor, int nfine, bool periodic, int idx[4], double w[4]) {
  if (factor == 1) {
    idx[0] = I;
    w[0] = 1;
    return 1;
  }
  idx[0] = 2 * I - 1;
  idx[1] = 2 * I;
  idx[2] = 2 * I + 1;
  idx[3] = 2 * I + 2;
  w[0] = 0.125;
  w[1] = 0.375;
  w[2] = 0.375;
  w[3] = 0.125;
  if (idx[0] < 0) {
    if (periodic) idx[0] += nfine;
    else idx[0] = idx[1];
  }
  if (idx[3] >= nfine) {
    if (periodic) idx[3] -= nfine;
    else idx[3] = idx[2];
  }
  return 4;
}
}  // namespace

template <class ExecSpace>
void PoissonSolver<ExecSpace>::residual_restrict(int l, int only_color) {
  // Restriction = R0 x R1 x R2 (one 1D factor per axis, see restrict_axis), applied as
  // two passes: t = (residual restricted along k), then b_coarse = t restricted along i, j.
  const Level& F = levels_[l];
  const Level& C = levels_[l + 1];
  const auto st = stencil_of<Level, Field>(F, periodic_);
  const Field x = F.x, b = F.b, r = F.r, t = F.t, cb = C.b;
  const int f0 = F.factor[0], f1 = F.factor[1], f2 = F.factor[2];
  const int n0 = F.n[0], n1 = F.n[1], n2 = F.n[2], N2 = C.n[2];
  const bool p0 = periodic_[0], p1 = periodic_[1], p2 = periodic_[2];
  if (runs_on_host<ExecSpace>() && settings_.fused_transfers) {
    // One thread per (i, j) row: the residual of each cell (of one colour when the
    // other's is zero) is computed once and scattered straight into the row of t
    // (the transpose of prolong_axis), never stored.
    const int start_step = only_color >= 0 ? 2 : 1;
    for_rows(
        "shoal::cfd::poisson::residual_restrict_rows", space_, n0 * n1, long(n0) * n1 * n2,
        KOKKOS_LAMBDA(const int row) {
          const int i = row / n1, j = row - (row / n1) * n1;
          for (int K = 0; K < N2; ++K) t(i, j, K) = 0;
          const int k0 = only_color >= 0 ? ((i + j + only_color) & 1) : 0;
          for (int k = k0; k < n2; k += start_step) {
            const double rho = b(i, j, k) - (st.diag(i, j, k) * x(i, j, k) - st.neighbours(x, i, j, k));
            if (f2 == 1) {
              t(i, j, k) = rho;
              continue;
            }
            const int c0 = k / 2;
            int c1 = (k % 2 == 0) ? c0 - 1 : c0 + 1;
            if (c1 < 0 || c1 >= N2) c1 = p2 ? (c1 + N2) % N2 : c0;
            t(i, j, c0) += 0.375 * rho;
            t(i, j, c1) += 0.125 * rho;
          }
        });
  } else {
    residual(l, x, b, r, only_color);
    for_cells(
        "shoal::cfd::poisson::restrict_k", space_, n0, n1, N2, KOKKOS_LAMBDA(const int i, const int j, const int K) {
          int c[4];
          double wc[4];
          const int nc = restrict_axis(K, f2, n2, p2, c, wc);
          double sum = 0;
          for (int u = 0; u < nc; ++u) sum += wc[u] * r(i, j, c[u]);
          t(i, j, K) = sum;
        });
  }
  for_cells(
      "shoal::cfd::poisson::restrict_ij", space_, C.n[0], C.n[1], C.n[2],
      KOKKOS_LAMBDA(const int I, const int J, const int K) {
        int a[4], bb[4];
        double wa[4], wb[4];
        const int na = restrict_axis(I, f0, n0, p0, a, wa);
        const int nb = restrict_axis(J, f1, n1, p1, bb, wb);
        double sum = 0;
        for (int s = 0; s < na; ++s) {
          double line = 0;
          for (int q = 0; q < nb; ++q) line += wb[q] * t(a[s], bb[q], K);
          sum += wa[s] * line;
        }
        cb(I, J, K) = sum;
      });
}

template <class ExecSpace>
void PoissonSolver<ExecSpace>::prolong_add(int l, int only_color) {
  const Level& F = levels_[l];
  const Level& C = levels_[l + 1];
  const Field x = F.x, xc = C.x;
  const int f0 = F.factor[0], f1 = F.factor[1], f2 = F.factor[2];
  const int N0 = C.n[0], N1 = C.n[1], N2 = C.n[2];
  const int n2 = F.n[2];
  const bool p0 = periodic_[0], p1 = periodic_[1], p2 = periodic_[2];
  // only_color >= 0: that colour only (k = 2 kk + parity), else every cell (kk = k).
  const int step = only_color >= 0 ? 2 : 1;
  if (runs_on_host<ExecSpace>() && settings_.fused_transfers) {
    // One thread per fine (i, j) row: the four coarse rows it draws on interpolated in
    // i, j once into the row of t, then along k for each cell (P = P0 x P1 x P2).
    const Field t = F.t;
    const int n1 = F.n[1];
    for_rows(
        "shoal::cfd::poisson::prolong_rows", space_, F.n[0] * n1, long(F.n[0]) * n1 * n2,
        KOKKOS_LAMBDA(const int row) {
          const int i = row / n1, j = row - (row / n1) * n1;
          int a0, a1, b0, b1;
          double wa0, wa1, wb0, wb1;
          prolong_axis(i, f0, N0, p0, a0, a1, wa0, wa1);
          prolong_axis(j, f1, N1, p1, b0, b1, wb0, wb1);
          for (int K = 0; K < N2; ++K)
            t(i, j, K) = wa0 * (wb0 * xc(a0, b0, K) + wb1 * xc(a0, b1, K)) +
                         wa1 * (wb0 * xc(a1, b0, K) + wb1 * xc(a1, b1, K));
          const int k0 = only_color >= 0 ? ((i + j + only_color) & 1) : 0;
          for (int k = k0; k < n2; k += step) {
            int c0, c1;
            double w0, w1;
            prolong_axis(k, f2, N2, p2, c0, c1, w0, w1);
            x(i, j, k) += w0 * t(i, j, c0) + w1 * t(i, j, c1);
          }
        });
    return;
  }
  for_cells(
      "shoal::cfd::poisson::prolong", space_, F.n[0], F.n[1], only_color >= 0 ? (n2 + 1) / 2 : n2,
      KOKKOS_LAMBDA(const int i, const int j, const int kk) {
        const int k = step * kk + (only_color >= 0 ? ((i + j + only_color) & 1) : 0);
        if (k >= n2) return;
        int a[2], b[2], c[2];
        double wa[2], wb[2], wc[2];
        prolong_axis(i, f0, N0, p0, a[0], a[1], wa[0], wa[1]);
        prolong_axis(j, f1, N1, p1, b[0], b[1], wb[0], wb[1]);
        prolong_axis(k, f2, N2, p2, c[0], c[1], wc[0], wc[1]);
        double sum = 0;
        for (int s = 0; s < 2; ++s)
          for (int t = 0; t < 2; ++t)
            for (int u = 0; u < 2; ++u) sum += wa[s] * wb[t] * wc[u] * xc(a[s], b[t], c[u]);
        x(i, j, k) += sum;
      });
}

template <class ExecSpace>
double PoissonSolver<ExecSpace>::dot_of(const Field& a, const Field& b) const {
  const Flat fa(a.data(), a.size()), fb(b.data(), b.size());
  return blas::dot(fa, fb);
}

template <class ExecSpace>
double PoissonSolver<ExecSpace>::vcycle(int l, const Field& dot_with, bool first_sweep_done) {
  Level& L = levels_[l];
  if (l + 1 == int(levels_.size())) {
    // Coarsest level: symmetric sweeps until nearly exact.
    // (at least four sweeps per cell across: a coarsest level left large by odd counts needs them)
    const int across = std::max(L.n[0], std::max(L.n[1], L.n[2]));
    int sweeps = std::max(settings_.coarse_sweeps, 4 * across);
    sweeps += sweeps % 2;
    const long cells = long(L.n[0]) * L.n[1] * L.n[2];
    if (cells > 512) {
      for (int s = 0; s < sweeps; ++s) smooth(l, L.x, L.b, 1, s % 2 == 0, s == 0);
      return dot_with.data() ? dot_of(dot_with, L.x) : 0.0;
    }
    // A small coarsest level: the same sweeps in one work item instead of one launch
    // per colour and sweep (the launches cost more than the work).
    const auto st = stencil_of<Level, Field>(L, periodic_);
    const Field x = L.x, b = L.b;
    const double omega = settings_.relaxation;
    const int n0 = L.n[0], n1 = L.n[1], n2 = L.n[2];
    for_rows(
        "shoal::cfd::poisson::coarsest", space_, 1, cells, KOKKOS_LAMBDA(const int) {
          for (int s = 0; s < sweeps; ++s)
            for (int pass = 0; pass < 2; ++pass) {
              const int color = (s % 2 == 0) ? pass : 1 - pass;
              const bool first = s == 0 && pass == 0, second = s == 0 && pass == 1;
              for (int i = 0; i < n0; ++i)
                for (int j = 0; j < n1; ++j)
                  for (int k = (i + j + color) & 1; k < n2; k += 2) st.gauss_seidel(x, b, i, j, k, omega, first, second);
            }
        });
    return dot_with.data() ? dot_of(dot_with, L.x) : 0.0;
  }
  // Sweeps per side: the finest level's own, the coarser ones' (cheap: an eighth of the
  // cells per level) as many as coarse_smooth asks when the finest level smooths at all.
  // Variable V-cycle: a small level (see PoissonSettings::small_level_growth) smooths
  // small_level_growth times as often as the next finer one.
  const auto cells_of = [&](int m) { return long(levels_[m].n[0]) * levels_[m].n[1] * levels_[m].n[2]; };
  // Capped like the coarsest level's sweeps: a few per cell across the level.
  const int growth = std::max(1, settings_.small_level_growth);
  const int cap = std::max(settings_.coarse_smooth, 4 * std::max(L.n[0], std::max(L.n[1], L.n[2])));
  int csl = settings_.coarse_smooth;
  for (int m = 1; m <= l; ++m)
    if (cells_of(m) < settings_.small_level_cells && cells_of(m) * settings_.small_level_ratio <= cells_of(0))
      csl = std::min(cap, csl * growth);
  const int pre = l == 0 ? settings_.pre_smooth : (settings_.pre_smooth > 0 ? csl : 0);
  const int post = l == 0 ? settings_.post_smooth : (settings_.post_smooth > 0 ? csl : 0);
  if (pre > 0) {
    if (first_sweep_done) smooth(l, L.x, L.b, pre - 1, true, false);
    else smooth(l, L.x, L.b, pre, true, true);
  } else {
    Kokkos::deep_copy(space_, L.x, 0.0);
  }
  // Red first then black: the black residual vanishes when the sweep is exact.
  const bool exact_sweep = pre > 0 && settings_.relaxation == 1.0;
  residual_restrict(l, exact_sweep ? 0 : -1);
  vcycle(l + 1);
  // Post-smoothing starts with black; with omega = 1 a black cell's new value does not
  // depend on its old one, so the correction is needed on the red cells only.
  const bool exact_post = post > 0 && settings_.relaxation == 1.0;
  prolong_add(l, exact_post ? 0 : -1);
  if (post > 0 && dot_with.data()) return smooth(l, L.x, L.b, post, false, false, dot_with);
  smooth(l, L.x, L.b, post, false, false);
  return dot_with.data() ? dot_of(dot_with, L.x) : 0.0;
}

template <class ExecSpace>
double PoissonSolver<ExecSpace>::precondition(const Field& r, const Field& z, bool first_sweep_done) {
  if (!settings_.multigrid) {
    const Field diag = levels_[0].diag;
    const auto& n = levels_[0].n;
    return reduce_cells(
        "shoal::cfd::poisson::jacobi", space_, n[0], n[1], n[2],
        KOKKOS_LAMBDA(const int i, const int j, const int k, double& acc) {
          const double d = diag(i, j, k);
          z(i, j, k) = d > 0 ? r(i, j, k) / d : 0.0;
          acc += r(i, j, k) * z(i, j, k);
        });
  }
  levels_[0].x = z;
  levels_[0].b = r;
  const double rz = vcycle(0, r, first_sweep_done);
  levels_[0].x = Field();
  levels_[0].b = Field();
  return rz;
}

template <class ExecSpace>
void PoissonSolver<ExecSpace>::remove_mean(const Field& f) const {
  const Flat flat(f.data(), f.size());
  double sum = 0;
  Kokkos::parallel_reduce(
      "shoal::cfd::poisson::mean", Kokkos::RangePolicy<ExecSpace>(space_, 0, flat.extent(0)),
      KOKKOS_LAMBDA(const int i, double& acc) { acc += flat(i); }, sum);
  // The mean over the grid's cells (over the processes it is split over: parallel::grid_world()).
  const auto& comm = parallel::grid_world();
  double totals[2] = {sum, double(flat.extent(0))};
  comm.sum(totals, 2);
  const double mean = totals[0] / totals[1];
  Kokkos::parallel_for(
      "shoal::cfd::poisson::remove_mean", Kokkos::RangePolicy<ExecSpace>(space_, 0, flat.extent(0)),
      KOKKOS_LAMBDA(const int i) { flat(i) -= mean; });
}

template <class ExecSpace>
PoissonResult PoissonSolver<ExecSpace>::solve(Field x, Field b) {
  if (hypre_) return solve_hypre(x, b);
  PoissonResult result;
  const std::size_t size = b.size();
  const Flat fb(b.data(), size), fr(r_.data(), size), fz(z_.data(), size), fp(p_.data(), size);
  if (singular_) remove_mean(b);
  // Every scalar of the Krylov iteration is a global reduction: each process steps alike.
  const auto& comm = parallel::grid_world();
  const double bnorm = std::sqrt(comm.sum(blas::dot(fb, fb)));
  if (!(bnorm > 0)) {
    Kokkos::deep_copy(space_, x, 0.0);
    result.converged = true;
    return result;
  }
  residual(0, x, b, r_, -1);
  double rnorm = std::sqrt(comm.sum(blas::dot(fr, fr)));
  result.relative_residual = rnorm / bnorm;
  if (result.relative_residual <= settings_.tolerance) {
    result.converged = true;
    return result;
  }
  double rz = comm.sum(precondition(r_, z_));
  // q = A p: by the full product at the top of each iteration, or (az: see
  // update_direction_product) carried along with the direction update.
  const bool az = az_from_residual();
  double pq = 0;
  if (az) pq = comm.sum(update_direction_product(0.0, 0.0, true, x, z_, r_, p_, q_));
  else Kokkos::deep_copy(space_, p_, z_);
  for (int it = 1; it <= settings_.max_iterations; ++it) {
    // Vector updates fused with the passes they follow: q = A p with p.q; r.z in the
    // V-cycle's last sweep; x, r and r.r together unless fused as below.
    if (!az) pq = comm.sum(apply_dot(p_, q_));
    if (!(pq > 0)) break;  // breakdown: A p p = 0 means p is in the null space
    const double alpha = rz / pq;
    // With a multigrid preconditioner that pre-smooths, r -= alpha q rides on its first
    // sweep (computed before the convergence test; wasted only on the last iteration)
    // and x += alpha p on the next direction update.
    const bool fuse = settings_.multigrid && settings_.pre_smooth > 0;
    rnorm = std::sqrt(
        comm.sum(fuse ? update_residual_and_sweep(alpha, q_, r_, z_) : update_solution(alpha, p_, q_, x, r_)));
    result.iterations = it;
    result.relative_residual = rnorm / bnorm;
    if (result.relative_residual <= settings_.tolerance) {
      if (fuse) blas::axpby(alpha, fp, 1.0, Flat(x.data(), size));
      result.converged = true;
      break;
    }
    const double rz_new = comm.sum(precondition(r_, z_, fuse));
    const double beta = rz_new / rz;
    rz = rz_new;
    if (az) pq = comm.sum(update_direction_product(alpha, beta, false, x, z_, r_, p_, q_));
    else if (fuse) update_direction(alpha, beta, x, z_, p_);
    else blas::axpby(1.0, fz, beta, fp);
  }
  if (singular_) remove_mean(x);
  return result;
}

#define SHOAL_INSTANTIATE_POISSON(SPACE) template class PoissonSolver<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_POISSON)

}  // namespace shoal::cfd
