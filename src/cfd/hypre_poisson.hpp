// The pressure solve distributed over the MPI processes through hypre's structured-grid
// interface (Struct PCG preconditioned by PFMG or SMG), behind PoissonSolver
// (PoissonSettings::backend = hypre_pfmg | hypre_smg).
//
// Every process holds the whole grid (the fluid is replicated; see docs/theory.md,
// "Distributed runs"): each one hands hypre its slab of cells along the grid's first axis
// (the balanced split of n0 over the processes), hypre solves over all of them, and the slabs
// of the solution are gathered back so that every process again holds the same field. The
// operator is PoissonSolver's, A x = sum_f beta_f (x_c - x_nb(f)), from the same face
// coefficients; a singular A (no Dirichlet face) gets its right-hand side and its solution
// made mean-free, as in the multigrid path.
//
// Index map: hypre's (x, y, z) is the grid's (k, j, i), so that a slab of i-planes of a
// LayoutRight (i, j, k) array is one contiguous block in hypre's x-fastest order.
#pragma once

#include <array>
#include <memory>

namespace shoal::cfd {

struct HypreResult {
  int iterations = 0;
  double relative_residual = 0;
};

class HyprePoisson {
 public:
  enum class Preconditioner { pfmg, smg };
  /// n: cells; periodic per axis. Uses MPI_COMM_WORLD over several processes, MPI_COMM_SELF on one.
  HyprePoisson(std::array<int, 3> n, std::array<bool, 3> periodic, Preconditioner pre, double tolerance,
               int max_iterations);
  ~HyprePoisson();
  HyprePoisson(const HyprePoisson&) = delete;
  HyprePoisson& operator=(const HyprePoisson&) = delete;

  /// Face coefficients of the whole grid, host LayoutRight arrays: bx (n0+1, n1, n2),
  /// by (n0, n1+1, n2), bz (n0, n1, n2+1), and whether the operator is singular (no Dirichlet
  /// face: PoissonSolver's decision). Rebuilds the matrix and the preconditioner.
  void set_coefficients(const double* bx, const double* by, const double* bz, bool singular);
  /// Solves A x = b; x (whole grid, host, LayoutRight) holds the initial guess and gets the
  /// solution on every process; b (whole grid) is read on this process's slab only.
  HypreResult solve(double* x, const double* b);

  /// This process's slab [i_begin, i_end) of the first axis.
  int i_begin() const { return i0_; }
  int i_end() const { return i1_; }

 private:
  struct State;
  std::unique_ptr<State> s_;
  std::array<int, 3> n_;
  std::array<bool, 3> periodic_;
  int i0_ = 0, i1_ = 0;
};

/// Whether this build has hypre (SHOAL_ENABLE_HYPRE, with MPI).
bool hypre_available();

}  // namespace shoal::cfd
