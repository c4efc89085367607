/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: rotational elastic beam bond of Huang, Mattson and Podgornay (eqs. 1-3).
------------------------------------------------------------------------- */

#ifdef BOND_CLASS
// clang-format off
BondStyle(hfrac/beam,BondHFRACBeam);
// clang-format on
#else

#ifndef LMP_BOND_HFRAC_BEAM_H
#define LMP_BOND_HFRAC_BEAM_H

#include "bond.h"

#include <vector>

namespace LAMMPS_NS {
namespace HFRAC_NS {
  struct BeamInput;
  struct BeamResult;
}    // namespace HFRAC_NS

class BondHFRACBeam : public Bond {
 public:
  BondHFRACBeam(class LAMMPS *);
  ~BondHFRACBeam() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double equilibrium_distance(int) override;
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_restart_settings(FILE *) override;
  void read_restart_settings(FILE *) override;
  void write_data(FILE *) override;
  double single(int, double, int, int, double &) override;
  void *extract(const char *, int &) override;

  // inputs of the beam between local atoms i1 and i2, ordered by tag (lower tag first; lo and
  // hi say which local index is which)
  void beam_input(int i1, int i2, int type, HFRAC_NS::BeamInput &in, int &lo, int &hi);
  // rotation since the reference state of every local and ghost disc, from its quaternion, for
  // bond_input: compute() calls it; other callers do when the discs may have turned since
  void prepare_rotations();
  // the same as beam_input for entry n of the neighbor bond list, with the per-bond constants
  // and reference geometry cached until the bond list is rebuilt
  void bond_input(int n, HFRAC_NS::BeamInput &in, int &lo, int &hi);
  // forces, torques and energy of bond list entry n; returns eq. 3's tau
  double evaluate(int n, HFRAC_NS::BeamResult &res, int &lo, int &hi);
  double overload(const HFRAC_NS::BeamInput &in, const HFRAC_NS::BeamResult &res) const;
  double mean_kn() const;
  double mean_epsc() const;
  // remove beam lo-hi (tags) everywhere and tell the listeners (hfrac_listener.h)
  void remove_beam(tagint lo, tagint hi);

 protected:
  double *kn_mean, *kn_sd, *ratio, *epsc_mean, *epsc_sd, *phic_mean, *phic_sd, *Phi;
  int *seed;
  int d0_radii;         // 1: stress-free length r_i + r_j; 0: reference centre distance
  int compression;      // 1: compressive strain counts in eq. 3
  int ref_index;        // index of the reference array in atom->darray
  double max_length;    // longest bond at init, for the communication cutoff check

  // per bond list entry: constants and reference geometry (they cost hashes, logs, atan2)
  std::vector<HFRAC_NS::BeamInput> cache;
  struct CacheKey {
    tagint lo, hi;
    int type;
    bool operator==(const CacheKey &o) const { return lo == o.lo && hi == o.hi && type == o.type; }
  };
  std::vector<CacheKey> cache_key;    // the bond of each cache entry
  bigint cache_ncalls;
  std::vector<double> rotation;    // per local and ghost disc (prepare_rotations): one atan2 per
                                   // disc instead of two per bond

  void allocate();
};

}    // namespace LAMMPS_NS

#endif
#endif
