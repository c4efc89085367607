"""Running the lmp binary with the HFRAC plugin from Python: one helper for the tests, the
examples and the benchmarks."""
import os
import subprocess
import time

# Open MPI's settings that a child mpirun needs (root, oversubscription); every other OMPI_,
# PMIX_, PRTE_ or OPAL_ variable belongs to this process's own MPI singleton (set once the
# lammps module has started MPI) and would break a child mpirun
KEEP = ("OMPI_ALLOW_RUN_AS_ROOT", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "OMPI_MCA_rmaps_base_oversubscribe")


def clean_env():
    """The environment for a child lmp or mpirun."""
    return {k: v for k, v in os.environ.items()
            if k in KEEP or not k.startswith(("OMPI_", "PMIX_", "PRTE_", "OPAL_"))}


def lmp(args, cwd, np_=1, timeout=None):
    """Run lmp with these arguments in cwd (under mpirun when np_ > 1); returns the finished
    process (stdout and stderr captured) and its wall time in seconds."""
    cmd = ["lmp"] + list(args)
    if np_ > 1:
        cmd = ["mpirun", "-np", str(np_), "--oversubscribe"] + cmd
    t = time.perf_counter()
    p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=clean_env(),
                       timeout=timeout)
    return p, time.perf_counter() - t
