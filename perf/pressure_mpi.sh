#!/bin/bash
# The pressure solve alone on 1, 2 and 4 processes, each backend, at 64^3 and 128^3
# (perf/pressure_mpi.cpp). Timed configurations keep processes x threads <= 2 on the 2-core
# development VM; the 4-process rows run oversubscribed (1 thread each) for the iteration
# counts only, their times are not a measurement. Writes perf/results/pressure_mpi.csv.
#   bash perf/pressure_mpi.sh [BUILD_DIR] [SIZES]
set -euo pipefail
BUILD=${1:-build}
SIZES=${2:-"64 128"}
OUT=perf/results/pressure_mpi.csv
B=$BUILD/perf/perf_pressure_mpi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
echo "backend,processes,threads,n,cells,iterations,relative_residual,setup_s,solve_s,timed" > $OUT
# One process without mpiexec (OpenMP threads bound as in every timed run; OpenMPI would bind the
# singleton process to one core, both threads on it); 2 processes bound to
# a core each (mpiexec --bind-to core, as perf/mpi_scaling.sh); 4 oversubscribed, unbound.
row() {  # processes threads backend timed
  case $1 in
    1) OMP_NUM_THREADS=$2 OMP_PROC_BIND=spread OMP_PLACES=threads OMPI_MCA_hwloc_base_binding_policy=none $B $3 $SIZES ;;
    2) OMP_NUM_THREADS=$2 mpirun --bind-to core -np 2 $B $3 $SIZES ;;
    *) OMP_NUM_THREADS=$2 mpirun --oversubscribe --bind-to none --mca mpi_yield_when_idle 1 -np $1 $B $3 $SIZES 2>/dev/null ;;
  esac | tail -n +2 | sed "s/\$/,$4/" | tee -a $OUT
}
for backend in multigrid hypre_pfmg hypre_smg; do
  row 1 1 $backend yes
  row 1 2 $backend yes
  row 2 1 $backend yes
  row 4 1 $backend no
done
echo "perf/pressure_mpi.sh: $OUT" >&2
