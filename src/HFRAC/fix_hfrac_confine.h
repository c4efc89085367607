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

class FixHFRACConfine : public Fix, public HFRAC_NS::RelaxListener, public HFRAC_NS::SpringSource {
 public:
  FixHFRACConfine(class LAMMPS *, int, char **);
  int setmask() override;
  void init() override;
  void setup(int) override;
  void post_force(int) override;
  double compute_vector(int) override;
  void beam_removed(tagint, tagint) override {}
  bool relaxed(int k) override;
  const std::vector<double> &springs() const override { return spring_by_tag; }
  int springs_version() const override { return version; }

 protected:
  double sxx, syy, sxy;    // far-field stress, compression positive
  std::string pores_file, region_id;
  bool built;
  int nedges;
  double length, enclosed;              // boundary length loaded, area the loaded polygon encloses
  std::vector<double> force_by_tag;     // 2 per tag: the traction force on each disc
  double surround;                      // the surround's stiffness per unit boundary length
  std::vector<double> spring_by_tag;    // 4 per tag: k, anchor x, y, theta (SpringSource)
  std::vector<double> springs_k;        // by tag: the springs' stiffness, before they are set
  bool anchored;                        // the springs' anchors are set
  int version;

  void build();
};

}    // namespace LAMMPS_NS

#endif
#endif
