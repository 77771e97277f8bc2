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
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_PROC_BIND=spread OMP_PLACES=threads
MPI="mpirun --oversubscribe --bind-to none --mca mpi_yield_when_idle 1"
echo "backend,processes,threads,n,cells,iterations,relative_residual,setup_s,solve_s,timed" > $OUT
row() {  # processes threads backend timed
  OMP_NUM_THREADS=$2 $MPI -np $1 $B $3 $SIZES | tail -n +2 | sed "s/\$/,$4/" | tee -a $OUT
}
for backend in multigrid hypre_pfmg hypre_smg; do
  row 1 1 $backend yes
  row 1 2 $backend yes
  row 2 1 $backend yes
  row 4 1 $backend no
done
echo "perf/pressure_mpi.sh: $OUT" >&2
