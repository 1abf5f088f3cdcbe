#!/bin/bash
# dtracer render clients as a Slurm job array: each array task is one
# single-threaded dtracer_client that waits for the server, reconnects after
# a drop, and ends (exit 0) when the server says QUIT.
#
#   DTRACER_TOKEN=secret sbatch --array=0-63 scripts/farm/slurm-clients.sh render-host 7000
#
# The token travels in the environment (sbatch exports it by default), never
# on a command line that `squeue` or `ps` would show. The server waits for
# the clients it was told to (--clients K); more may join later.
#SBATCH --job-name=dtracer-clients
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=2G
#SBATCH --time=04:00:00
#SBATCH --output=dtracer-client-%A_%a.log
set -euo pipefail
server=${1:?usage: sbatch --array=0-N $0 SERVER [PORT]}
port=${2:-7000}
client=${DTRACER_CLIENT:-dtracer_client}
echo "task ${SLURM_ARRAY_TASK_ID:-0} of job ${SLURM_ARRAY_JOB_ID:-?} on $(hostname)" >&2
# exec: Slurm's SIGTERM at the time limit or on scancel reaches the client,
# which leaves at its next packet boundary.
exec "$client" --retry "$server" "$port"
