"""Running the lmp binary with the HFRAC plugin from Python, and the input header that reads a
disc network with the HFRAC styles: one helper for the tests, the examples and the benchmarks."""
import os
import re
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


def command(args, np_=1):
    """The command line of lmp with these arguments, under mpirun when np_ > 1."""
    cmd = ["lmp"] + list(args)
    return ["mpirun", "-np", str(np_), "--oversubscribe"] + cmd if np_ > 1 else cmd


def lmp(args, cwd, np_=1, timeout=None):
    """Run lmp with these arguments in cwd (under mpirun when np_ > 1); returns the finished
    process (stdout and stderr captured) and its wall time in seconds."""
    cmd = command(args, np_)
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


def run_input(out, input_path, variables, np_=1, watch=None, every=2.0):
    """Run lmp on an input file in out with these -var variables (under mpirun when np_ > 1),
    log to out/log.lammps; watch(): called every `every` seconds while it runs (progress).
    Returns the wall time; a failed run raises RuntimeError with the log's end."""
    args = ["-in", input_path, "-log", "log.lammps", "-screen", "none"]
    for k, v in variables.items():
        args += ["-var", k, str(v)]
    t = time.perf_counter()
    proc = subprocess.Popen(command(args, np_), cwd=out, env=clean_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    while watch is not None and proc.poll() is None:
        time.sleep(every)
        watch()
    err = proc.communicate()[1]
    wall = time.perf_counter() - t
    if watch is not None:
        watch()
    if proc.returncode != 0:
        path = os.path.join(out, "log.lammps")
        log = ""
        if os.path.exists(path):
            with open(path) as f:
                log = f.read()[-1500:]
        raise RuntimeError(f"lmp failed in {out}:\n{log}\n{err[-800:]}")
    return wall


def error_line(text):
    """LAMMPS's ERROR line in a run's output (or the end of the text when there is none)."""
    lines = [l for l in text.splitlines() if l.startswith("ERROR")]
    return lines[0] if lines else text[-300:]


def log_times(path, total=False):
    """Wall times of a run from its log.lammps: the loop, fix hfrac/relax's relaxation (force
    evaluations, assemblies, linear solves) and fix hfrac/flow's (assembly, AMG setup, Krylov,
    direct solves, gather and volumes), and the coupling solves: of the last run command, or with total of
    all of them (a script that runs one step at a time: the fixes report each run); and the
    relaxations that stopped above their tolerance (with fix hfrac/relax unconverged continue),
    over all runs."""
    with open(path) as f:
        text = f.read()
    runs = (lambda m: m) if total else (lambda m: m[-1:])
    out = {}
    m = runs(re.findall(r"Loop time of ([0-9.eE+-]+)", text))
    out["loop_s"] = sum(map(float, m)) if m else float("nan")
    m = runs(re.findall(r"force evaluations ([0-9.]+) s, \d+ assemblies ([0-9.]+) s, linear "
                        r"solves ([0-9.]+) s", text))
    out["relax_s"] = sum(float(x) for r in m for x in r) if m else float("nan")
    m = runs(re.findall(r"assembly ([0-9.]+) s, AMG setup ([0-9.]+) s, Krylov solve ([0-9.]+) s, "
                        r"(?:direct solve ([0-9.]+) s, )?gather and volumes ([0-9.]+) s", text))
    out["flow_s"] = sum(float(x) for r in m for x in r if x) if m else float("nan")
    m = runs(re.findall(r"in this run (\d+) coupling solves", text))
    out["coupling_solves"] = sum(map(int, m))
    # printed only by a run that had any: the sum over the log's runs
    m = re.findall(r"(\d+) relaxations stopped above tol", text)
    out["unconverged_relaxations"] = sum(map(int, m))
    return out
