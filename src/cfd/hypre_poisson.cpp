// hypre Struct PCG + PFMG/SMG behind PoissonSolver: see hypre_poisson.hpp.
#include "cfd/hypre_poisson.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "parallel/communicator.hpp"

#ifdef SHOAL_HAVE_HYPRE
#include <mpi.h>

#include <HYPRE_struct_ls.h>
#endif

namespace shoal::cfd {

#ifdef SHOAL_HAVE_HYPRE

bool hypre_available() { return true; }

namespace {

void check(int code, const char* what) {
  if (code != 0) {
    char message[256] = {0};
    HYPRE_DescribeError(code, message);
    HYPRE_ClearAllErrors();
    throw std::runtime_error(std::string("shoal::cfd: hypre ") + what + " failed: " + message);
  }
}

// The balanced split of n cells over p processes: the first n % p get one more.
void slab(int n, int p, int r, int& begin, int& end) {
  const int base = n / p, extra = n % p;
  begin = r * base + (r < extra ? r : extra);
  end = begin + base + (r < extra ? 1 : 0);
}

}  // namespace

struct HyprePoisson::State {
  MPI_Comm comm = MPI_COMM_SELF;
  int rank = 0, size = 1;
  Preconditioner pre = Preconditioner::pfmg;
  double tolerance = 1e-8;
  int max_iterations = 200;
  bool singular = true;
  HYPRE_StructGrid grid = nullptr;
  HYPRE_StructStencil stencil = nullptr;
  HYPRE_StructMatrix A = nullptr;
  HYPRE_StructVector b = nullptr, x = nullptr;
  HYPRE_StructSolver solver = nullptr, precond = nullptr;
  std::vector<int> counts, displs;  // gather of the slabs, in doubles
  std::vector<double> values;       // host scratch
  bool ready = false;

  void destroy_solver() {
    if (solver) HYPRE_StructPCGDestroy(solver);
    if (precond) {
      if (pre == Preconditioner::pfmg) HYPRE_StructPFMGDestroy(precond);
      else HYPRE_StructSMGDestroy(precond);
    }
    solver = precond = nullptr;
  }
  ~State() {
    destroy_solver();
    if (x) HYPRE_StructVectorDestroy(x);
    if (b) HYPRE_StructVectorDestroy(b);
    if (A) HYPRE_StructMatrixDestroy(A);
    if (stencil) HYPRE_StructStencilDestroy(stencil);
    if (grid) HYPRE_StructGridDestroy(grid);
  }
};

HyprePoisson::HyprePoisson(std::array<int, 3> n, std::array<bool, 3> periodic, Preconditioner pre, double tolerance,
                           int max_iterations)
    : s_(std::make_unique<State>()), n_(n), periodic_(periodic) {
  // A periodic axis of one cell couples nothing (PoissonSolver zeroes its faces): not periodic here.
  for (int d = 0; d < 3; ++d) periodic_[d] = periodic[d] && n[d] > 1;
  periodic = periodic_;
  State& s = *s_;
  if (pre == Preconditioner::smg && (periodic_[0] || periodic_[1] || periodic_[2]))
    throw std::invalid_argument(
        "shoal::cfd: the hypre SMG pressure solve does not converge with periodic axes (relative residual "
        "0.3-1.2 after 500 iterations, tests/mpi/mpi_test_pressure.cpp): use pressure_solver = \"hypre_pfmg\"");
  s.comm = parallel::world().size() > 1 ? MPI_COMM_WORLD : MPI_COMM_SELF;
  MPI_Comm_rank(s.comm, &s.rank);
  MPI_Comm_size(s.comm, &s.size);
  s.pre = pre;
  s.tolerance = tolerance;
  s.max_iterations = max_iterations;
  if (n[0] < s.size)
    throw std::invalid_argument("shoal::cfd: the hypre pressure solve splits the grid's " + std::to_string(n[0]) +
                                " x-layers over " + std::to_string(s.size) + " processes: use fewer processes");
  slab(n[0], s.size, s.rank, i0_, i1_);
  const int plane = n[1] * n[2];
  s.counts.resize(s.size);
  s.displs.resize(s.size);
  for (int r = 0; r < s.size; ++r) {
    int a, e;
    slab(n[0], s.size, r, a, e);
    s.counts[r] = (e - a) * plane;
    s.displs[r] = a * plane;
  }
  check(HYPRE_StructGridCreate(s.comm, 3, &s.grid), "grid");
  HYPRE_Int lower[3] = {0, 0, i0_}, upper[3] = {n[2] - 1, n[1] - 1, i1_ - 1};
  check(HYPRE_StructGridSetExtents(s.grid, lower, upper), "grid extents");
  HYPRE_Int period[3] = {periodic[2] ? n[2] : 0, periodic[1] ? n[1] : 0, periodic[0] ? n[0] : 0};
  check(HYPRE_StructGridSetPeriodic(s.grid, period), "grid periodicity");
  check(HYPRE_StructGridAssemble(s.grid), "grid assembly");
  // Entry 0 the cell, then k-1, k+1, j-1, j+1, i-1, i+1 (hypre's -x, +x, -y, +y, -z, +z).
  HYPRE_Int offsets[7][3] = {{0, 0, 0}, {-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
  check(HYPRE_StructStencilCreate(3, 7, &s.stencil), "stencil");
  for (int e = 0; e < 7; ++e) check(HYPRE_StructStencilSetElement(s.stencil, e, offsets[e]), "stencil entry");
  check(HYPRE_StructMatrixCreate(s.comm, s.grid, s.stencil, &s.A), "matrix");
  check(HYPRE_StructMatrixInitialize(s.A), "matrix initialisation");
  check(HYPRE_StructVectorCreate(s.comm, s.grid, &s.b), "vector");
  check(HYPRE_StructVectorInitialize(s.b), "vector initialisation");
  check(HYPRE_StructVectorCreate(s.comm, s.grid, &s.x), "vector");
  check(HYPRE_StructVectorInitialize(s.x), "vector initialisation");
}

HyprePoisson::~HyprePoisson() = default;

void HyprePoisson::set_coefficients(const double* bx, const double* by, const double* bz, bool singular) {
  State& s = *s_;
  const int n0 = n_[0], n1 = n_[1], n2 = n_[2];
  const long local = long(i1_ - i0_) * n1 * n2;
  s.values.assign(std::size_t(7 * local), 0.0);
  // A face on a non-periodic boundary couples to nothing: its beta (0 Neumann, > 0 Dirichlet)
  // goes into the diagonal only.
  auto fx = [&](int i, int j, int k) { return bx[(long(i) * n1 + j) * n2 + k]; };
  auto fy = [&](int i, int j, int k) { return by[(long(i) * (n1 + 1) + j) * n2 + k]; };
  auto fz = [&](int i, int j, int k) { return bz[(long(i) * n1 + j) * (n2 + 1) + k]; };
  long c = 0;
  for (int i = i0_; i < i1_; ++i)
    for (int j = 0; j < n1; ++j)
      for (int k = 0; k < n2; ++k, ++c) {
        double* v = &s.values[std::size_t(7 * c)];
        const double w[6] = {fz(i, j, k), fz(i, j, k + 1), fy(i, j, k), fy(i, j + 1, k), fx(i, j, k), fx(i + 1, j, k)};
        const bool edge[6] = {k == 0 && !periodic_[2], k == n2 - 1 && !periodic_[2],
                              j == 0 && !periodic_[1], j == n1 - 1 && !periodic_[1],
                              i == 0 && !periodic_[0], i == n0 - 1 && !periodic_[0]};
        double diag = 0;
        for (int e = 0; e < 6; ++e) {
          diag += w[e];
          v[1 + e] = edge[e] ? 0.0 : -w[e];
        }
        v[0] = diag;
      }
  s.singular = singular;
  // A singular operator (no Dirichlet face: the constants are its null space) gets cell 0
  // pinned: its diagonal grows by one face coefficient, as if that cell had a Dirichlet face.
  // With b mean-free the pinned system's solution is the singular one's with x_0 = 0 exactly
  // (summing A x + d x_0 e_0 = b over the cells gives d x_0 = sum b = 0), and PCG converges
  // on it, where on the singular system PFMG's cycles let the constant drift and stall it.
  if (s.singular && i0_ == 0 && i1_ > 0) {
    double pin = 0;
    for (int e = 1; e < 7; ++e) pin = std::max(pin, -s.values[std::size_t(e)]);
    s.values[0] += pin > 0 ? pin : 1.0;
  }
  HYPRE_Int lower[3] = {0, 0, i0_}, upper[3] = {n2 - 1, n1 - 1, i1_ - 1};
  HYPRE_Int entries[7] = {0, 1, 2, 3, 4, 5, 6};
  check(HYPRE_StructMatrixSetBoxValues(s.A, lower, upper, 7, entries, s.values.data()), "matrix values");
  check(HYPRE_StructMatrixAssemble(s.A), "matrix assembly");
  // A new operator: a new preconditioner hierarchy (set up at the next solve, with its vectors).
  s.destroy_solver();
  check(HYPRE_StructPCGCreate(s.comm, &s.solver), "PCG");
  HYPRE_StructPCGSetTol(s.solver, s.tolerance);
  HYPRE_StructPCGSetMaxIter(s.solver, s.max_iterations);
  HYPRE_StructPCGSetTwoNorm(s.solver, 1);  // |r| / |b| in the 2-norm, as the multigrid path
  HYPRE_StructPCGSetRelChange(s.solver, 0);
  HYPRE_StructPCGSetPrintLevel(s.solver, 0);
  if (s.pre == Preconditioner::pfmg) {
    check(HYPRE_StructPFMGCreate(s.comm, &s.precond), "PFMG");
    HYPRE_StructPFMGSetMaxIter(s.precond, 1);
    HYPRE_StructPFMGSetTol(s.precond, 0.0);
    HYPRE_StructPFMGSetZeroGuess(s.precond);
    HYPRE_StructPFMGSetRelaxType(s.precond, 2);  // symmetric red-black Gauss-Seidel
    HYPRE_StructPFMGSetNumPreRelax(s.precond, 1);
    HYPRE_StructPFMGSetNumPostRelax(s.precond, 1);
    HYPRE_StructPCGSetPrecond(s.solver, HYPRE_StructPFMGSolve, HYPRE_StructPFMGSetup, s.precond);
  } else {
    check(HYPRE_StructSMGCreate(s.comm, &s.precond), "SMG");
    HYPRE_StructSMGSetMaxIter(s.precond, 1);
    HYPRE_StructSMGSetTol(s.precond, 0.0);
    HYPRE_StructSMGSetZeroGuess(s.precond);
    HYPRE_StructSMGSetNumPreRelax(s.precond, 1);
    HYPRE_StructSMGSetNumPostRelax(s.precond, 1);
    HYPRE_StructPCGSetPrecond(s.solver, HYPRE_StructSMGSolve, HYPRE_StructSMGSetup, s.precond);
  }
  s.ready = false;
}

HypreResult HyprePoisson::solve(double* x, const double* b) {
  State& s = *s_;
  const int n1 = n_[1], n2 = n_[2];
  const long plane = long(n1) * n2, local = long(i1_ - i0_) * plane;
  const double* bl = b + long(i0_) * plane;
  double* xl = x + long(i0_) * plane;
  HypreResult result;
  // Mean-free right-hand side on a singular operator (the multigrid path's remove_mean),
  // and the norm the relative residual is measured against.
  double sum = 0;
  for (long c = 0; c < local; ++c) sum += bl[c];
  MPI_Allreduce(MPI_IN_PLACE, &sum, 1, MPI_DOUBLE, MPI_SUM, s.comm);
  const double mean = s.singular ? sum / (double(n_[0]) * plane) : 0.0;
  s.values.resize(std::size_t(local));
  double bb = 0;
  for (long c = 0; c < local; ++c) {
    s.values[std::size_t(c)] = bl[c] - mean;
    bb += s.values[std::size_t(c)] * s.values[std::size_t(c)];
  }
  MPI_Allreduce(MPI_IN_PLACE, &bb, 1, MPI_DOUBLE, MPI_SUM, s.comm);
  if (!(bb > 0)) {
    for (long c = 0; c < long(n_[0]) * plane; ++c) x[c] = 0.0;
    return result;
  }
  HYPRE_Int lower[3] = {0, 0, i0_}, upper[3] = {n2 - 1, n1 - 1, i1_ - 1};
  check(HYPRE_StructVectorSetBoxValues(s.b, lower, upper, s.values.data()), "right-hand side");
  check(HYPRE_StructVectorAssemble(s.b), "right-hand side assembly");
  check(HYPRE_StructVectorSetBoxValues(s.x, lower, upper, xl), "initial guess");
  check(HYPRE_StructVectorAssemble(s.x), "initial guess assembly");
  if (!s.ready) {
    check(HYPRE_StructPCGSetup(s.solver, s.A, s.b, s.x), "PCG setup");
    s.ready = true;
  }
  // PCG reports a non-convergence through its error flag; the iteration count and the
  // residual say so to the caller, as the multigrid path does.
  const int code = HYPRE_StructPCGSolve(s.solver, s.A, s.b, s.x);
  if (code != 0 && !HYPRE_CheckError(code, HYPRE_ERROR_CONV)) check(code, "PCG solve");
  HYPRE_ClearAllErrors();
  HYPRE_Int iterations = 0;
  HYPRE_StructPCGGetNumIterations(s.solver, &iterations);
  double residual = 0;
  HYPRE_StructPCGGetFinalRelativeResidualNorm(s.solver, &residual);
  result.iterations = int(iterations);
  result.relative_residual = residual;
  check(HYPRE_StructVectorGetBoxValues(s.x, lower, upper, s.values.data()), "solution");
  double xs = 0;
  for (long c = 0; c < local; ++c) xs += s.values[std::size_t(c)];
  MPI_Allreduce(MPI_IN_PLACE, &xs, 1, MPI_DOUBLE, MPI_SUM, s.comm);
  const double xmean = s.singular ? xs / (double(n_[0]) * plane) : 0.0;
  for (long c = 0; c < local; ++c) s.values[std::size_t(c)] -= xmean;
  // Every process gets every slab: the grid is whole on each.
  MPI_Allgatherv(s.values.data(), int(local), MPI_DOUBLE, x, s.counts.data(), s.displs.data(), MPI_DOUBLE, s.comm);
  return result;
}

#else  // no hypre in this build

bool hypre_available() { return false; }

struct HyprePoisson::State {};

HyprePoisson::HyprePoisson(std::array<int, 3> n, std::array<bool, 3> periodic, Preconditioner, double, int)
    : n_(n), periodic_(periodic) {
  throw std::invalid_argument(
      "shoal::cfd: this build has no hypre (configure with MPI and Debian's libhypre-dev, SHOAL_ENABLE_HYPRE=ON)");
}
HyprePoisson::~HyprePoisson() = default;
void HyprePoisson::set_coefficients(const double*, const double*, const double*, bool) {}
HypreResult HyprePoisson::solve(double*, const double*) { return {}; }

#endif

}  // namespace shoal::cfd
