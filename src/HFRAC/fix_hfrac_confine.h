/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: confinement by a prescribed far-field stress, as tractions on the outer
   boundary edges of the bond triangles.
------------------------------------------------------------------------- */

#ifdef FIX_CLASS
// clang-format off
FixStyle(hfrac/confine,FixHFRACConfine);
// clang-format on
#else

#ifndef LMP_FIX_HFRAC_CONFINE_H
#define LMP_FIX_HFRAC_CONFINE_H

#include "fix.h"
#include "hfrac_listener.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class FixHFRACConfine : public Fix, public HFRAC_NS::RelaxListener {
 public:
  FixHFRACConfine(class LAMMPS *, int, char **);
  int setmask() override;
  void init() override;
  void setup(int) override;
  void post_force(int) override;
  double compute_vector(int) override;
  void beam_removed(tagint, tagint) override {}
  bool relaxed(int k) override;

 protected:
  double sxx, syy, sxy;    // far-field stress, compression positive
  std::string pores_file, region_id;
  bool built;
  int nedges;
  double length, enclosed;             // boundary length loaded, area the loaded polygon encloses
  std::vector<double> force_by_tag;    // 2 per tag: the traction force on each disc

  void build();
};

}    // namespace LAMMPS_NS

#endif
#endif
