/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: linear repulsion between discs that are not (or no longer) bonded.
------------------------------------------------------------------------- */

#ifdef PAIR_CLASS
// clang-format off
PairStyle(hfrac/contact,PairHFRACContact);
// clang-format on
#else

#ifndef LMP_PAIR_HFRAC_CONTACT_H
#define LMP_PAIR_HFRAC_CONTACT_H

#include "pair.h"

namespace LAMMPS_NS {

class PairHFRACContact : public Pair {
 public:
  PairHFRACContact(class LAMMPS *);
  ~PairHFRACContact() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_data(FILE *) override;
  void write_data_all(FILE *) override;
  double single(int, int, int, int, double, double, double, double &) override;

  // contact distance of local atoms i, j: r_i + r_j, or the reference distance if smaller
  double contact_distance(int i, int j) const;
  double stiffness(int itype, int jtype) const { return kc[itype][jtype]; }

 protected:
  double **kc;
  int ref_index;
  double max_radius;

  void allocate();
};

}    // namespace LAMMPS_NS

#endif
#endif
