# Dask configuration of a Slurm cluster for python -m rtwin.batch / rtwin.batch
# (dask-jobqueue's SLURMCluster reads the "jobqueue: slurm:" block).
# Edit the paths, partition and account for your site; slurm_batch.py loads
# this file, and prints the job script it would submit with --dry-run.
# One job = one single-threaded worker: rtwin's tasks are single-threaded C++.
jobqueue:
  slurm:
    name: rtwin-worker        # the job name (-J)
    cores: 1                  # CPU cores per job (--cpus-per-task)
    processes: 1              # Dask worker processes per job
    memory: 4GB               # per job (--mem); a replay task needs < 1 GB
    walltime: "02:00:00"      # HH:MM:SS (-t)
    queue: normal             # partition (-p)
    account: null             # -A, if your site needs one
    interface: null           # e.g. ib0 for the workers' network
    # The environment with rtwin installed, on a file system every node sees
    # (or installed the same on each node: pip install "rtwin[batch]").
    python: /shared/rtwin/.venv/bin/python
    job-script-prologue:
      - source /shared/rtwin/.venv/bin/activate
      - export OMP_NUM_THREADS=1
    job-extra-directives:
      - --output=rtwin-worker-%j.log
    # Scratch of each worker (shipped inputs, results before they go back).
    local-directory: $TMPDIR
    death-timeout: 120        # s a worker waits for the scheduler
