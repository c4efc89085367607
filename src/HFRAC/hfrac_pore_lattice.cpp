/* ----------------------------------------------------------------------
   HFRAC: reference geometry, bonds and pores file shared by the pore-lattice styles.
------------------------------------------------------------------------- */

#include "hfrac_pore_lattice.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "hfrac_reference.h"

#include <algorithm>
#include <cstdio>
#include <cstring>

using namespace LAMMPS_NS;
using namespace HFRAC_NS;

RefGeom HFRAC_NS::gather_reference(LAMMPS *lmp, std::vector<char> &present)
{
  Atom *atom = lmp->atom;
  const int idx = reference_index(lmp);
  double **ref = atom->darray[idx];
  std::vector<double> mine;
  double box[2] = {0.0, 0.0};
  for (int i = 0; i < atom->nlocal; i++) {
    mine.push_back((double) atom->tag[i]);
    mine.push_back(ref[i][REF_X]);
    mine.push_back(ref[i][REF_Y]);
    box[0] = std::max(box[0], ref[i][REF_LX]);
    box[1] = std::max(box[1], ref[i][REF_LY]);
  }
  const auto all = allgatherv(mine, MPI_DOUBLE, lmp->world);
  RefGeom g;
  MPI_Allreduce(box, &g.lx, 1, MPI_DOUBLE, MPI_MAX, lmp->world);
  MPI_Allreduce(box + 1, &g.ly, 1, MPI_DOUBLE, MPI_MAX, lmp->world);
  const tagint ntag = atom->map_tag_max;
  g.x.assign(ntag + 1, 0.0);
  g.y.assign(ntag + 1, 0.0);
  present.assign(ntag + 1, 0);
  for (size_t k = 0; k < all.size(); k += 3) {
    const auto t = (tagint) all[k];
    g.x[t] = all[k + 1];
    g.y[t] = all[k + 2];
    present[t] = 1;
  }
  return g;
}

std::vector<std::pair<tagint, tagint>> HFRAC_NS::gather_bonds(LAMMPS *lmp)
{
  Atom *atom = lmp->atom;
  std::vector<tagint> mine;
  for (int i = 0; i < atom->nlocal; i++)
    for (int m = 0; m < atom->num_bond[i]; m++) {
      if (atom->bond_type[i][m] <= 0) continue;
      const tagint a = atom->tag[i], b = atom->bond_atom[i][m];
      mine.push_back(std::min(a, b));
      mine.push_back(std::max(a, b));
    }
  const auto all = allgatherv(mine, MPI_LMP_TAGINT, lmp->world);
  std::vector<std::pair<tagint, tagint>> pairs;
  pairs.reserve(all.size() / 2);
  for (size_t k = 0; k < all.size(); k += 2) pairs.emplace_back(all[k], all[k + 1]);
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}
std::vector<std::array<tagint, 3>> HFRAC_NS::read_pores_file(LAMMPS *lmp, const std::string &file,
                                                             const std::string &who,
                                                             const std::vector<char> &present)
{
  std::vector<tagint> flat;
  int n = 0;
  if (lmp->comm->me == 0) {
    FILE *fp = fopen(file.c_str(), "r");
    if (!fp)
      lmp->error->one(FLERR, "Cannot open {} pores file {}: {}", utils::lowercase(who), file,
                      utils::getsyserror());
    char line[256];
    while (fgets(line, sizeof(line), fp)) {
      if (line[0] == '#' || strspn(line, " \t\r\n") == strlen(line)) continue;
      long long a, b, c;
      int end = 0;
      if (sscanf(line, "%lld %lld %lld %n", &a, &b, &c, &end) != 3 || line[end] != '\0') {
        fclose(fp);
        lmp->error->one(FLERR, "{} pores file {}: bad line: {}", who, file, utils::trim(line));
      }
      flat.push_back(a);
      flat.push_back(b);
      flat.push_back(c);
    }
    fclose(fp);
    n = flat.size();
  }
  MPI_Bcast(&n, 1, MPI_INT, 0, lmp->world);
  flat.resize(n);
  MPI_Bcast(flat.data(), n, MPI_LMP_TAGINT, 0, lmp->world);
  std::vector<std::array<tagint, 3>> tri;
  for (int k = 0; k < n; k += 3) {
    std::array<tagint, 3> t = {flat[k], flat[k + 1], flat[k + 2]};
    for (tagint a : t)
      if (a < 1 || a >= (tagint) present.size() || !present[a])
        lmp->error->all(FLERR, "{} pores file {}: atom {} does not exist", who, file, a);
    std::sort(t.begin(), t.end());
    tri.push_back(t);
  }
  return tri;
}
