"""A build without hypre: the plugin builds, the mechanics run, and fix hfrac/flow stops with a
clear error. Builds a second plugin in build/nohypre (about a minute)."""
import os
import re
import subprocess
import sys

from conftest import TOP, clean_env, header

sys.path.insert(0, os.path.join(TOP, "examples", "flow"))
import verify  # noqa: E402


def cache_value(key):
    text = open(os.path.join(TOP, "build", "CMakeCache.txt")).read()
    return re.search(rf"^{key}:\w+=(.*)$", text, re.M).group(1)


def test_build_without_hypre(tmp):
    out = os.path.join(TOP, "build", "nohypre")
    subprocess.run(["cmake", "-S", TOP, "-B", out, "-G", "Ninja", "-D", "CMAKE_BUILD_TYPE=Release",
                    "-D", "HFRAC_HYPRE=OFF", "-D", f"LAMMPS_SOURCE_DIR={cache_value('LAMMPS_SOURCE_DIR')}",
                    "-D", f"LAMMPS_PREFIX={cache_value('LAMMPS_PREFIX')}"],
                   check=True, capture_output=True)
    subprocess.run(["cmake", "--build", out, "--target", "hfracplugin", "-j", "2"], check=True,
                   capture_output=True)
    assert "hypre" not in subprocess.run(["ldd", os.path.join(out, "hfracplugin.so")],
                                         capture_output=True, text=True).stdout.lower()
    net, data = verify.packing(str(tmp), 10.0, 10.0, 1)
    env = {**clean_env(), "LAMMPS_PLUGIN_PATH": out}

    def lmp(text):
        (tmp / "in.test").write_text(text)
        return subprocess.run(["lmp", "-in", "in.test", "-log", "none", "-nocite"], cwd=tmp,
                              capture_output=True, text=True, env=env)

    p = lmp(header(data) + "fix qs all hfrac/relax\nrun 0\n")
    assert p.returncode == 0, p.stdout[-2000:]
    p = lmp(header(data) + "fix flow all hfrac/flow\nrun 0\n")
    assert p.returncode != 0
    assert "Fix hfrac/flow requires HFRAC built with hypre" in p.stdout, p.stdout[-2000:]
