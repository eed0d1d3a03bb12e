"""rtwin.batch on a Slurm cluster through dask-jobqueue, configured by
slurm.yaml beside this file (or --config FILE).

    python slurm_batch.py --dry-run
    python slurm_batch.py TRIAL... --out DIR [--jobs N] [--ship-inputs] [--cache DIR]

--dry-run prints the job script that each worker job would be submitted
with, and submits nothing. Otherwise N jobs (one single-threaded worker
each) are submitted, the trials are replayed as `python -m rtwin.batch
replay` does, and the jobs end with the script. Trial paths are resolved here;
without a shared file system give --ship-inputs (the trials go to the
workers by content and the results come back; the cache stays here).
Needs dask-jobqueue (pip install dask-jobqueue) on the login node.
"""

import argparse
import os
import sys

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))


def load_config(path):
    """The "jobqueue: slurm:" block of the Dask configuration file `path` as
    SLURMCluster's keyword arguments (job-script-prologue -> job_script_prologue;
    the config's name is the job's name). The same file works as a Dask
    configuration file (~/.config/dask/jobqueue.yaml) for SLURMCluster()."""
    with open(path) as f:
        block = (yaml.safe_load(f) or {}).get("jobqueue", {}).get("slurm")
    if not isinstance(block, dict):
        raise ValueError(f"{path}: no 'jobqueue: slurm:' block")
    return {("job_name" if k == "name" else k.replace("-", "_")): v for k, v in block.items()}


def make_cluster(config_path, **overrides):
    """A SLURMCluster from the configuration file (and `overrides`); submits
    nothing until scaled. The scheduler runs in this process (the login node)."""
    from dask_jobqueue import SLURMCluster

    return SLURMCluster(**{**load_config(config_path), **overrides})


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trials", nargs="*", metavar="TRIAL")
    parser.add_argument("--config", default=os.path.join(HERE, "slurm.yaml"))
    parser.add_argument("--out", default="slurm_replay")
    parser.add_argument("--jobs", type=int, default=8, help="worker jobs, in [1, 1000]")
    parser.add_argument("--cache", default=None)
    parser.add_argument("--ship-inputs", action="store_true")
    parser.add_argument("--dry-run", action="store_true", help="print the job script only")
    a = parser.parse_args()
    if not 1 <= a.jobs <= 1000:
        parser.error(f"--jobs: must be in [1, 1000] (got {a.jobs})")
    if not a.dry_run and not a.trials:
        parser.error("give trial files, or --dry-run")
    with make_cluster(a.config) as cluster:
        if a.dry_run:
            print(cluster.job_script())
            return 0
        import rtwin.batch
        from distributed import Client

        cluster.scale(jobs=a.jobs)
        with Client(cluster) as client:
            r = rtwin.batch.replay(a.trials, a.out, client=client, cache=a.cache,
                                   ship_inputs=a.ship_inputs)
        print(f"{r['computed']} tasks computed, {r['cached']} from the cache; "
              f"wrote {os.path.join(a.out, 'report.json')}")
    return 0


# The guard is needed: Dask starts processes that import this file.
if __name__ == "__main__":
    sys.exit(main())
