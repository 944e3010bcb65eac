#!/bin/bash
# A millsim sweep on a SLURM cluster: a Dask scheduler, one one-thread Dask worker per core on every node of
# the job, and `millsim sweep` pointed at the scheduler. Submit with: sbatch examples/sweeps/slurm_job.sh
# The nodes must share the working folder and have the same millsim installed (docs/sweeps.md).
#SBATCH --job-name=millsim-sweep
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=16
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
set -euo pipefail
export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1
SCHEDULER_FILE="$PWD/scheduler-$SLURM_JOB_ID.json"
dask scheduler --scheduler-file "$SCHEDULER_FILE" &
srun dask worker --scheduler-file "$SCHEDULER_FILE" --nthreads 1 --nworkers 1 --no-nanny &
while [ ! -f "$SCHEDULER_FILE" ]; do sleep 2; done
ADDRESS=$(python -c "import json, sys; print(json.load(open(sys.argv[1]))['address'])" "$SCHEDULER_FILE")
millsim sweep examples/sweeps/seed002_speed_fill.toml -o seed002-sweep --scheduler "$ADDRESS"
