#!/bin/bash
# Slurm template for granslepc batch sweeps (granslepc sweep JOB.toml): copy, adapt the #SBATCH lines, then
#   sbatch --export=ALL,JOB=run/paper/sweeps/figure4-curve.toml,OUT=curve.h5 sweep.sbatch
# (figure4-curve.toml has 4 tasks, a branch of the marginal curve each: --ntasks=4 is all it can use;
# figure4.toml and figure12.toml, a full critical search per h, use one rank per thickness;
# channel-width.toml, a W-sweep, one task per width: --ntasks=10, about 3 GiB each)
# --resume starts a fresh run or completes a partial one from its journal OUT.parts, so a job killed at its
# time limit, preempted or requeued (--requeue) loses only the tasks that were in flight: resubmit it as is.
#SBATCH --job-name=granslepc-sweep
#SBATCH --nodes=1
#SBATCH --ntasks=16
#SBATCH --cpus-per-task=1
#SBATCH --time=02:00:00
#SBATCH --requeue
#SBATCH --output=granslepc-sweep-%j.out
##SBATCH --partition=PARTITION          (site-specific: uncomment and fill in)
##SBATCH --account=ACCOUNT
set -euo pipefail
: "${JOB:?set JOB to the job file}" "${OUT:?set OUT to the result file}"
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
export OPENBLAS_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
unset PYTHONPATH

# One task per rank (a task is one flow's dispersion relation, one channel width's modes, one thickness's critical
# search or one branch of a marginal curve; they are handed out dynamically). For large resolutions give each task several ranks: --ranks-per-task 4.
srun --mpi=pmix apptainer exec granslepc.sif granslepc sweep "$JOB" -o "$OUT" --resume

# Native install instead of the container:
#   srun .venv/bin/granslepc sweep "$JOB" -o "$OUT" --resume
