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

#include <vector>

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
  void write_restart_settings(FILE *) override;
  void read_restart_settings(FILE *) override;
  void read_restart(FILE *) override;
  void write_data(FILE *) override;
  void write_data_all(FILE *) override;
  double single(int, int, int, int, double, double, double, double &) override;

  // contact distance of local atoms i, j: r_i + r_j, or the reference distance if smaller
  double contact_distance(int i, int j) const;
  bool touching(int i, int j, double rsq, double &dc) const;
  double stiffness(int itype, int jtype) const { return kc[itype][jtype]; }

  // discs (by tag, nonzero: inert) whose contacts are switched off: the loose pieces of fix
  // hfrac/relax loose free, set by that fix; null: none
  const std::vector<char> *inert = nullptr;
  bool is_inert(tagint tag) const
  {
    return inert && tag >= 0 && tag < (tagint) inert->size() && (*inert)[tag];
  }

  /* The contact law, one kernel for compute(), single() and the relaxation: overlap delta of
     discs with contact distance dc. The stiffness rises linearly from 0 to k over the onset
     delta < w = onset dc, so that force and stiffness are continuous (a kink in the force
     makes Newton cycle at a contact's threshold); beyond it the force is k (delta - w / 2).
     Gives the energy, the repulsive force and the stiffness. */
  void law(double delta, double k, double dc, double &energy, double &force, double &stiff) const
  {
    const double w = onset * dc;
    if (delta < w) {
      energy = k * delta * delta * delta / (6.0 * w);
      force = 0.5 * k * delta * delta / w;
      stiff = k * delta / w;
    } else {
      const double e = delta - 0.5 * w;
      energy = k * (0.5 * e * e + w * w / 24.0);
      force = k * e;
      stiff = k;
    }
  }

 protected:
  double **kc;
  int ref_index;
  double max_radius;
  double onset;    // width of the stiffness onset, as a fraction of the contact distance

  void allocate();
};

}    // namespace LAMMPS_NS

#endif
#endif
