#!/usr/bin/env bash
# Loop time of the tension test (examples/uniaxial/in.uniaxial, tol 1e-6) with the plugin of
# this tree and of an older commit, alternating, so both see the same machine:
#   ./hfrac setup && bash bench/compare.sh fd13e49 [seeds...]
set -eu
old=${1:?commit to compare against}; shift
seeds=${*:-1 4}
top=$(cd "$(dirname "$0")/.." && pwd)
out=$top/bench/out/compare
source "$top/build/env.sh"
rm -rf "$out/src"; mkdir -p "$out"
git -C "$top" worktree add -f --detach "$out/src" "$old" >/dev/null
trap 'git -C "$top" worktree remove --force "$out/src"' EXIT
cmake -S "$out/src" -B "$out/build" -G Ninja -D CMAKE_BUILD_TYPE=Release \
  -D LAMMPS_SOURCE_DIR="$(sed -n 's/^LAMMPS_SOURCE_DIR:PATH=//p' "$top/build/CMakeCache.txt")" \
  -D LAMMPS_PREFIX="$(sed -n 's/^LAMMPS_PREFIX:[A-Z]*=//p' "$top/build/CMakeCache.txt")" >/dev/null
cmake --build "$out/build" >/dev/null
for s in $seeds; do
  d=$out/seed$s; mkdir -p "$d"
  [ -f "$d/sample.data" ] || /usr/bin/python3 -c "import sys; sys.path.insert(0, '$top/python'); \
from hfrac.packing import pack, write_triangles; from hfrac import write_data; \
n = pack(50, 100, seed=$s); write_data('$d/sample.data', n); write_triangles('$d/sample.data.triangles', n)"
  for k in 1 2 3; do
    for plugin in "$out/build" "$top/build"; do
      (cd "$d" && LAMMPS_PLUGIN_PATH=$plugin lmp -in "$top/examples/uniaxial/in.uniaxial" \
        -var data sample.data -var seed "$s" -var out "$d" -var potdir "$top/potentials" \
        -log "$d/log.lammps" -screen none)
      echo "seed $s $([ "$plugin" = "$top/build" ] && echo new || echo "$old") loop" \
        "$(awk '/^Loop time/ {print $4}' "$d/log.lammps") s, beams removed" \
        "$(grep -vc '^#' "$d/breaks.txt")"
    done
  done
done
