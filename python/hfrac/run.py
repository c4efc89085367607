"""Running the lmp binary with the HFRAC plugin from Python, and the input header that reads a
disc network with the HFRAC styles: one helper for the tests, the examples and the benchmarks."""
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


# the beam constants of the examples (examples/flow/in.well, examples/confine/in.confine)
BOND_COEFF = "bond_coeff * kn 1.0 0.1 ratio 0.2 epsc 0.003 0.0003 phic 0.005 0.0005 Phi 0.5 seed 4242"


def header(data, newton="on on", boundary="f f p", bond_style="hfrac/beam", kc=1.0,
           bond_coeff=BOND_COEFF, cutoff=None):
    """Input lines that read a 2D disc network (data file) with the HFRAC styles: newton pair
    and bond, the box's boundary, the contact stiffness kc, the bond_coeff line, and the ghost
    cutoff (None: LAMMPS's default)."""
    comm = "comm_modify vel yes" + (f" cutoff {cutoff}" if cutoff else "")
    return f"""dimension 2
units lj
atom_style bpm/sphere
boundary {boundary}
newton {newton}
{comm}
special_bonds lj 0 1 1 coul 1 1 1
bond_style {bond_style}
pair_style hfrac/contact
read_data {data}
pair_coeff * * {kc}
{bond_coeff}
"""


def markdown_table(rows, cols, digits=4):
    """A markdown table of the dicts rows in the columns cols (floats to digits significant
    digits), for the benchmarks' results."""
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(f"{r[c]:.{digits}g}" if isinstance(r[c], float) else str(r[c])
                                       for c in cols) + " |")
    return "\n".join(lines)
