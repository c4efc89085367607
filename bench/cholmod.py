#!/usr/bin/env python3
"""CHOLMOD (SuiteSparse) against fix hfrac/relax's own factor (Eigen's simplicial LDL^T with the
rank-one modifications of src/HFRAC/hfrac_ldlt.h) on the relaxation's tangent stiffness (issue 10).
Prints a table; writes bench/results/cholmod.{md,json} (packings and the program go to
bench/out/cholmod/, not kept).

  ./hfrac bench cholmod        packings of 50 x 100 (the uniaxial sample), 100 x 100 and
                               200 x 200 (the vertical-well scenes of issue 12); per matrix the
                               numeric factorisation, a solve and a removed beam (downdate and
                               solve), Eigen against CHOLMOD supernodal and simplicial, CHOLMOD
                               with Debian's reference BLAS and with OpenBLAS.
  ./hfrac bench cholmod --orderings [--sizes 200x200]
                               CHOLMOD's analysis forced to AMD, METIS and NESDIS in turn:
                               nnz(L) and factorisation flops of each (the solves' and the
                               factorisations' work), against Eigen's AMD; writes
                               bench/results/cholmod_orderings.{md,json}.

`./hfrac bench cholmod` installs libsuitesparse-dev (./hfrac, BENCH_DEBS). OpenBLAS is unpacked
into bench/out/cholmod/openblas and put first on LD_LIBRARY_PATH for the OpenBLAS rows only:
installing it would switch the machine's BLAS (Debian's alternatives) for numpy and hypre too.
"""
import argparse
import glob
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(TOP, "python"))
from hfrac.run import markdown_table  # noqa: E402
from hfrac.packing import main as packing_main  # noqa: E402

OUT = os.path.join(HERE, "out", "cholmod")
RESULTS = os.path.join(HERE, "results")
SIZES = [(50, 100), (100, 100), (200, 200)]


def build():
    exe = os.path.join(OUT, "cholmod")
    src = os.path.join(HERE, "cholmod.cpp")
    if not os.path.exists(exe) or os.path.getmtime(exe) < os.path.getmtime(src):
        subprocess.run(["g++", "-O2", "-DNDEBUG", "-std=c++17", "-I/usr/include/eigen3",
                        "-I/usr/include/suitesparse", "-I" + os.path.join(TOP, "src", "HFRAC"),
                        src, "-o", exe, "-lcholmod"], check=True)
    return exe


def openblas():
    """OpenBLAS's libblas.so.3 and liblapack.so.3, unpacked from Debian's package, not installed"""
    root = os.path.join(OUT, "openblas")
    libs = glob.glob(os.path.join(root, "usr", "lib", "*", "openblas-pthread"))
    if not libs:
        os.makedirs(root, exist_ok=True)
        subprocess.run(["apt-get", "download", "-q", "libopenblas0-pthread"], cwd=root, check=True)
        deb = glob.glob(os.path.join(root, "*.deb"))[0]
        subprocess.run(["dpkg-deb", "-x", deb, root], check=True)
        libs = glob.glob(os.path.join(root, "usr", "lib", "*", "openblas-pthread"))
    return libs[0]


def packing(size):
    """the packing of a size WxH (seed 1), made once"""
    w, h = size.split("x")
    data = os.path.join(OUT, f"p{size}.data")
    if not os.path.exists(data):
        packing_main(["--width", w, "--height", h, "--seed", "1", "--out", data])
    return data


def measure(exe, args, blas_path=None):
    """one run of the program, one thread, with that BLAS first on the library path"""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    if blas_path:
        env["LD_LIBRARY_PATH"] = blas_path + ":" + env.get("LD_LIBRARY_PATH", "")
    r = subprocess.run([exe] + args, env=env, capture_output=True, text=True, check=True)
    res = json.loads(r.stdout)
    res["log"] = r.stderr.strip()
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sizes", nargs="*", default=[f"{w}x{h}" for w, h in SIZES])
    ap.add_argument("--orderings", action="store_true",
                    help="fill and flops of CHOLMOD's AMD, METIS and NESDIS orderings instead")
    a = ap.parse_args()
    os.makedirs(OUT, exist_ok=True)
    os.makedirs(RESULTS, exist_ok=True)
    exe = build()
    if a.orderings:
        return orderings(exe, a)
    blas = {"reference": None, "openblas": openblas()}
    rows = []
    for size in a.sizes:
        data = packing(size)
        for name, path in blas.items():
            res = measure(exe, [data, str(a.repeats)], path)
            res["blas"], res["size"] = name, size
            rows.append(res)
            e, cs, cl = res["eigen"], res["cholmod_supernodal"], res["cholmod_simplicial"]
            print(f"{size} {name}: factor eigen {e['factor']:.4f} s, cholmod supernodal "
                  f"{cs['factor']:.4f} s, simplicial {cl['factor']:.4f} s; remove beam eigen "
                  f"{e['remove_beam'] * 1e3:.2f} ms, cholmod {cl['remove_beam'] * 1e3:.2f} ms",
                  flush=True)
    table = []
    for r in rows:
        e, cs, cl = r["eigen"], r["cholmod_supernodal"], r["cholmod_simplicial"]
        table.append({
            "sample": r["size"], "discs": r["discs"], "unknowns": r["unknowns"],
            "BLAS": r["blas"],
            "nnz(L) Eigen / CHOLMOD": r["nnz_L_eigen"] / r["nnz_L_cholmod"],
            "Eigen factor (s)": e["factor"],
            "CHOLMOD supernodal factor (s)": cs["factor"],
            "Eigen / supernodal": e["factor"] / cs["factor"],
            "CHOLMOD simplicial factor (s)": cl["factor"],
            "Eigen solve (ms)": 1e3 * e["solve"],
            "solve over the descending copy (ms)": 1e3 * e["solve_descending_copy"],
            "supernodal solve (ms)": 1e3 * cs["solve"],
            "Eigen removal + solve (ms)": 1e3 * e["remove_beam"],
            "CHOLMOD removal + solve (ms)": 1e3 * cl["remove_beam"],
        })
    cols = list(table[0].keys())
    md = markdown_table(table, cols, 3)
    print(md)
    with open(os.path.join(RESULTS, "cholmod.md"), "w") as f:
        f.write("# CHOLMOD against the relaxation's LDL^T (`./hfrac bench cholmod`)\n\n")
        f.write(f"Median of {a.repeats} repeats, one thread, one run.\n\n" + md + "\n")
    with open(os.path.join(RESULTS, "cholmod.json"), "w") as f:
        json.dump(rows, f, indent=1)


def orderings(exe, a):
    names = {2: "AMD", 3: "METIS", 4: "NESDIS"}
    rows, table = [], []
    for size in a.sizes:
        data = packing(size)
        for code, name in names.items():
            res = measure(exe, [data, "1", str(code)])
            res["size"], res["ordering_name"] = size, name
            rows.append(res)
            table.append({"sample": size, "unknowns": res["unknowns"], "ordering": name,
                          "nnz(L)": res["nnz_L_cholmod"],
                          "nnz(L) / Eigen's AMD": res["nnz_L_cholmod"] / res["nnz_L_eigen"],
                          "factorisation flops": res["flops_cholmod"]})
            print(size, name, res["nnz_L_cholmod"], res["flops_cholmod"], flush=True)
    md = markdown_table(table, list(table[0].keys()), 4)
    print(md)
    with open(os.path.join(RESULTS, "cholmod_orderings.md"), "w") as f:
        f.write("# Fill-reducing orderings of the relaxation's matrix (`./hfrac bench cholmod "
                "--orderings`)\n\nCHOLMOD's analysis with one ordering forced; Eigen's AMD "
                "(what fix hfrac/relax uses) for the ratio.\n\n" + md + "\n")
    with open(os.path.join(RESULTS, "cholmod_orderings.json"), "w") as f:
        json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
