# slurm.py: a Parsl configuration for running sinkdem campaigns on a Slurm cluster.
# Name it in the campaign (`[parsl] config = "slurm.py"`) and run `sinkdem campaign FILE --executor
# parsl`
# on the login node. Each Parsl block is one Slurm job on one node holding RUNS_PER_NODE workers;
# each
# run's engine is a job step of that job (`srun --ntasks=NP --mpi=pmi2`, started by sinkdem inside
# the
# allocation), so `squeue -s` lists one step per run in flight. This file is the one the tests run
# on
# a one-node Slurm (tests/test_slurm.py); set the SINKDEM_SLURM_* variables below or edit the
# defaults.
import math
import os
import sys

from parsl.addresses import address_by_interface
from parsl.config import Config
from parsl.executors import HighThroughputExecutor
from parsl.launchers import SimpleLauncher
from parsl.providers import SlurmProvider

PARTITION = os.environ.get("SINKDEM_SLURM_PARTITION", "compute")
ACCOUNT = os.environ.get("SINKDEM_SLURM_ACCOUNT") or None
INTERFACE = os.environ.get(
    "SINKDEM_SLURM_INTERFACE", "ib0"
)  # the login node's interface the nodes reach
CORES_PER_NODE = int(os.environ.get("SINKDEM_SLURM_CORES_PER_NODE", "32"))
WALLTIME = os.environ.get(
    "SINKDEM_SLURM_WALLTIME", "04:00:00"
)  # SIGTERM at the end: runs record "interrupted"


def make_config(run_dir: str, jobs: int, np: int = 1) -> Config:
    """`jobs` runs at once (executor.jobs, --jobs), each with `np` MPI ranks (executor.np, --np)."""
    runs_per_node = max(1, min(jobs, CORES_PER_NODE // np))
    nodes = math.ceil(jobs / runs_per_node)  # one block (Slurm job) per node
    return Config(
        run_dir=run_dir,
        executors=[
            HighThroughputExecutor(
                label="sinkdem_slurm",
                address=address_by_interface(INTERFACE),
                max_workers_per_node=runs_per_node,
                cores_per_worker=np,
                provider=SlurmProvider(
                    partition=PARTITION,
                    account=ACCOUNT,
                    nodes_per_block=1,
                    init_blocks=nodes,
                    min_blocks=0,
                    max_blocks=nodes,
                    walltime=WALLTIME,
                    exclusive=False,
                    scheduler_options=f"#SBATCH --ntasks-per-node={runs_per_node * np}",
                    # this venv, on a file system the nodes see
                    worker_init=f"source {sys.prefix}/bin/activate",
                    launcher=SimpleLauncher(),
                ),
            )
        ],
    )
