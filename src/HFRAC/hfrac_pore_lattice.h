/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: what the styles built on the bond triangles (the pores) share: the reference
   positions by tag, the bonds present, the pores file, and allgatherv. Every rank gets the
   same copy (documented shortcut of fix hfrac/flow: O(atoms) memory per rank).
------------------------------------------------------------------------- */

#ifndef LMP_HFRAC_PORE_LATTICE_H
#define LMP_HFRAC_PORE_LATTICE_H

#include "pointers.h"

#include <array>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace LAMMPS_NS {
namespace HFRAC_NS {

  // every rank's values, concatenated in rank order
  template <typename T>
  std::vector<T> allgatherv(const std::vector<T> &mine, MPI_Datatype type, MPI_Comm comm)
  {
    int nprocs, n = mine.size();
    MPI_Comm_size(comm, &nprocs);
    std::vector<int> counts(nprocs), displs(nprocs, 0);
    MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
    for (int p = 1; p < nprocs; p++) displs[p] = displs[p - 1] + counts[p - 1];
    std::vector<T> all(displs.back() + counts.back());
    MPI_Allgatherv(mine.data(), n, type, all.data(), counts.data(), displs.data(), type, comm);
    return all;
  }

  // reference positions by tag, and the reference box lengths of periodic directions (0: not)
  struct RefGeom {
    std::vector<double> x, y;
    double lx = 0.0, ly = 0.0;
    void delta(tagint a, tagint b, double &dx, double &dy) const
    {
      dx = x[b] - x[a];
      dy = y[b] - y[a];
      if (lx > 0.0) dx -= lx * std::round(dx / lx);
      if (ly > 0.0) dy -= ly * std::round(dy / ly);
    }
  };

  // the reference geometry of all atoms on every rank; present[tag] = 1 for existing atoms
  RefGeom gather_reference(LAMMPS *lmp, std::vector<char> &present);

  // all bonds present now, as sorted unique (lower tag, higher tag) pairs
  std::vector<std::pair<tagint, tagint>> gather_bonds(LAMMPS *lmp);

  // the triangles of a pores file (three atom IDs a line, '#' comments), each sorted, on
  // every rank; one-line errors (prefixed by who) for a bad line or an atom that does not exist
  std::vector<std::array<tagint, 3>> read_pores_file(LAMMPS *lmp, const std::string &file,
                                                     const std::string &who,
                                                     const std::vector<char> &present);

}    // namespace HFRAC_NS
}    // namespace LAMMPS_NS

#endif
