/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: the stress-free reference state of the disc network.
   Each atom carries its reference position and rotation in a fix property/atom
   (array hfrac_ref: x0, y0, theta0, set-flag, and the periodic box lengths at capture, so
   that reference vectors across a periodic boundary are unwrapped with the reference box
   and not the present, deformed one), which moves with the atom through
   sorting, migration, restart files and write_data/read_data. Stress-free bond
   lengths and chord angles are derived from it, so no per-bond history is kept.
------------------------------------------------------------------------- */

#ifndef LMP_HFRAC_REFERENCE_H
#define LMP_HFRAC_REFERENCE_H

#include "pointers.h"

namespace LAMMPS_NS {
namespace HFRAC_NS {

  static constexpr const char *REF_FIX_ID = "HFRAC_REF";
  static constexpr const char *REF_NAME = "hfrac_ref";
  static constexpr int REF_X = 0, REF_Y = 1, REF_THETA = 2, REF_SET = 3, REF_LX = 4, REF_LY = 5,
                       REF_NCOL = 6;

  // index of the hfrac_ref array in atom->darray; creates the fix property/atom if absent
  int reference_index(LAMMPS *lmp);

  // set the reference of every owned atom that has none yet to its present state
  void capture_reference(LAMMPS *lmp, int index);

  // reference vector from local atom i to local atom j, as the minimum image in the
  // reference box of atom i
  void reference_delta(double **ref, int i, int j, double &dx, double &dy);

}    // namespace HFRAC_NS
}    // namespace LAMMPS_NS

#endif
