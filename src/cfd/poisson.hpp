// Variable-coefficient Poisson solver for the projection step:
//   A x = b,   (A x)_c = sum over the six faces f of c of  beta_f (x_c - x_nb(f)),
// i.e. A = -div(beta grad) on cell centres, with beta_f = (eps_f / rho_f) / h^2 on a
// face (see FluidSolver::build_pressure_operator). A face on a non-periodic boundary
// has neighbour value 0: beta_f = 0 there makes it a Neumann face, beta_f > 0 a
// Dirichlet face (value 0 at the wall). A is symmetric positive (semi-)definite; with
// no Dirichlet face its null space is the constants, which the solver removes.
//
// Solver: conjugate gradients preconditioned by one geometric multigrid V-cycle
// (red-black Gauss-Seidel smoothing, symmetric; trilinear prolongation and its transpose
// (weights 3/8, 1/8 per coarsened axis) as the restriction, so the cycle is symmetric;
// face coefficients averaged onto coarse faces; axes coarsened
// only while their spacing is within 1.5x of the finest, so anisotropic cells are
// semi-coarsened until they are nearly isotropic).
#pragma once

#include <Kokkos_Core.hpp>

#include "cfd/hypre_poisson.hpp"

#include <array>
#include <memory>
#include <vector>

namespace shoal::cfd {

/// Which solver: shoal's multigrid-preconditioned CG (every process solves the whole grid), or
/// hypre's Struct PCG with PFMG or SMG as the preconditioner, distributed over the processes
/// (cfd/hypre_poisson.hpp; builds with SHOAL_ENABLE_HYPRE).
enum class PoissonBackend { multigrid, hypre_pfmg, hypre_smg };

struct PoissonSettings {
  PoissonBackend backend = PoissonBackend::multigrid;
  double tolerance = 1e-10;  // relative residual |b - A x| / |b|
  int max_iterations = 200;
  int pre_smooth = 1, post_smooth = 1;  // red-black sweeps per V-cycle side on the finest level
  int coarse_smooth = 2;                // ... and on every coarser level (an eighth of the cells each)
  // ... times small_level_growth per small level (a variable V-cycle), small meaning fewer
  // than small_level_cells cells and at most 1/small_level_ratio of the finest level's:
  // such levels cost little (a 32^3 grid's 8^3 level; on host backends it runs on one
  // thread without launches), and the nearly exact coarse correction saves an iteration
  // (perf/poisson: 10 -> 9 at 32^3 and 64^3 to 1e-8). On a grid of a few thousand cells
  // the levels just below the finest are not small (growing them there cost 15-20%).
  int small_level_growth = 2;
  long small_level_cells = 2048;
  long small_level_ratio = 64;
  int coarse_sweeps = 8;
  double relaxation = 1.0;  // SOR factor of the red-black sweeps (symmetric either way)
  bool multigrid = true;  // false: Jacobi-preconditioned CG (for comparison)
  // Host backends: residual and restriction along k fused in one pass over (i, j) rows, and
  // the red-black passes and row reductions as (i, j) row loops.
  // false: the device path (per-cell kernels) everywhere; same operator.
  bool fused_transfers = true;
  // q = A p carried along with the direction update from the V-cycle's exact last red
  // pass (stencil on the black cells only); false: a full matrix-vector product per iteration.
  bool carried_product = true;
};

struct PoissonResult {
  int iterations = 0;
  double relative_residual = 0;
  bool converged = false;
};

template <class ExecSpace>
class PoissonSolver {
 public:
  using memory_space = typename ExecSpace::memory_space;
  using device_type = Kokkos::Device<ExecSpace, memory_space>;
  using Field = Kokkos::View<double***, Kokkos::LayoutRight, device_type>;
  using Flat = Kokkos::View<double*, Kokkos::LayoutRight, device_type, Kokkos::MemoryTraits<Kokkos::Unmanaged>>;

  struct Level {
    std::array<int, 3> n{};
    std::array<int, 3> factor{1, 1, 1};  // coarsening factor to the next level
    Field bx, by, bz, diag;               // face coefficients (n+1 along their axis), diagonal
    Field x, b, r;
    Field t;  // residual restricted along k only (n0 x n1 x n2/factor[2]), between the two restriction passes
  };

  /// n: cells; h: spacing; periodic: per axis. Coefficients are set afterwards.
  PoissonSolver(ExecSpace space, std::array<int, 3> n, std::array<double, 3> h,
                std::array<bool, 3> periodic, PoissonSettings settings = {});

  /// Fine-level face coefficients, to be filled by the caller (shape n+1 along the axis;
  /// for a periodic axis entries 0 and n must be equal), then call update_coefficients().
  Field coefficient(int axis) const;
  /// Rebuilds the diagonal and every coarse level from the fine coefficients.
  void update_coefficients();

  /// Solves A x = b; x holds the initial guess on entry. b is modified (its mean
  /// is removed when A is singular). Returns iterations and the final residual.
  PoissonResult solve(Field x, Field b);

  /// y = A x on the finest level (for tests and residual checks).
  void apply(const Field& x, const Field& y) const;
  /// One symmetric multigrid V-cycle as a preconditioner: z = M r; returns r . z.
  /// first_sweep_done: z already holds the fine level's first (zero-guess) sweep.
  double precondition(const Field& r, const Field& z, bool first_sweep_done = false);
  /// One red-black Gauss-Seidel sweep on level 0 (the work unit of perf/poisson).
  void smooth_once(const Field& x, const Field& b);

  int levels() const { return int(levels_.size()); }
  const Level& level(int l) const { return levels_[l]; }
  bool singular() const { return singular_; }
  const PoissonSettings& settings() const { return settings_; }
  PoissonSettings& settings() { return settings_; }

  // The solver's steps, public only because CUDA forbids extended device lambdas in private
  // member functions; not for callers.
  /// V-cycle from level l down; returns dot_with . x of level l when dot_with is set.
  double vcycle(int l, const Field& dot_with = Field(), bool first_sweep_done = false);
  /// Red-black sweeps; with dot_with set, returns dot_with . x after the last pass.
  double smooth(int l, const Field& x, const Field& b, int sweeps, bool red_first, bool zero_guess,
                const Field& dot_with = Field());
  double dot_of(const Field& a, const Field& b) const;
  /// r = b - A x; only_color >= 0 computes that colour and writes 0 on the other.
  void residual(int l, const Field& x, const Field& b, const Field& r, int only_color) const;
  /// b of level l+1 = restriction of the residual of level l (one colour or all: -1).
  void residual_restrict(int l, int only_color);
  void prolong_add(int l, int only_color);  // x of level l+1 added into x of level l (one colour or all: -1)
  void remove_mean(const Field& f) const;
  double apply_dot(const Field& x, const Field& y) const;  // y = A x; returns x.y
  /// x += alpha p, r -= alpha q; returns r.r
  double update_solution(double alpha, const Field& p, const Field& q, const Field& x, const Field& r) const;
  /// r -= alpha q fused with the fine level's zero-guess first sweep into z; returns r.r
  double update_residual_and_sweep(double alpha, const Field& q, const Field& r, const Field& z);
  /// x += alpha p, then p = z + beta p
  void update_direction(double alpha, double beta, const Field& x, const Field& z, const Field& p) const;
  /// x += alpha p, p = z + beta p and q = A z + beta q (q = A p without a full matrix-vector
  /// product: z = M r ends on an exact red pass, so (A z) = r on red cells and only the black
  /// cells need the stencil); returns p . q. first: p = z, q = A z (x, old p and q unread).
  double update_direction_product(double alpha, double beta, bool first, const Field& x, const Field& z,
                                  const Field& r, const Field& p, const Field& q) const;
  /// whether update_direction_product applies: the V-cycle's last pass is an exact red pass
  bool az_from_residual() const;

 private:
  ExecSpace space_;
  std::array<double, 3> h_;
  std::array<bool, 3> periodic_;
  PoissonSettings settings_;
  std::vector<Level> levels_;
  bool singular_ = true;
  Field r_, z_, p_, q_;  // Krylov vectors on the fine level
  std::unique_ptr<HyprePoisson> hypre_;  // the hypre backends
  PoissonResult solve_hypre(Field x, Field b);
};

}  // namespace shoal::cfd
