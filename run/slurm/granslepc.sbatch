#!/bin/bash
# Slurm batch template for granslepc: copy it, adapt the #SBATCH lines, submit with
#   sbatch granslepc.sbatch
# Default: the Apptainer image (apptainer build --fakeroot granslepc.sif containers/granslepc.def), launched hybrid:
# srun starts the ranks, the OpenMPI inside the container joins through PMIx.
#SBATCH --job-name=granslepc
#SBATCH --nodes=1
#SBATCH --ntasks=8
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --output=granslepc-%j.out
##SBATCH --partition=PARTITION          (site-specific: uncomment and fill in)
##SBATCH --account=ACCOUNT
##SBATCH --mem-per-cpu=2G
set -euo pipefail

# Site modules, if needed (names differ between sites):
#   module load apptainer               (or: module load singularity)
# 'srun --mpi=list' must show pmix (pmix_v3/pmix_v4); otherwise ask the site which PMI to use.

# One thread per MPI rank (OpenBLAS/OpenMP would otherwise start one per core in every rank).
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
export OPENBLAS_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
# Complex PETSc/SLEPc build instead of the real one (the variable reaches the container):
#   export GRANSLEPC_SCALAR=complex
# Apptainer binds the working directory and $HOME; bind other folders with: apptainer exec --bind /scratch ...
# A host PYTHONPATH would leak into the container: keep it out.
unset PYTHONPATH

# --h --nubar is inverted on rank 0 (then broadcast) from the inverse-map table shipped with granslepc for the
# paper's material; for other materials pass a known starting point, e.g. from `granslepc baseflow --h --nubar
# --json` run once, with --guess THETA NU_WALL, so that no rank builds a table.
srun --mpi=pmix apptainer exec granslepc.sif granslepc spectrum --e 0.6 --phi 0.05 --h 12.8 --nubar 0.13 \
    --guess 21.27 0.0615 --k 0.2 -o result.h5

# Native install instead of the container (./run/setup made .venv on a shared file system, with the
# system's OpenMPI, which must be the MPI the site's Slurm supports):
#   srun .venv/bin/granslepc spectrum --e 0.6 --phi 0.05 --h 12.8 --nubar 0.13 --guess 21.27 0.0615 --k 0.2 -o result.h5
# (add --mpi=pmix or the site's PMI type if srun does not default to it)
