/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: the listener of the relaxation. A fix that must hear of every beam that
   bond_style hfrac/beam removes (BondHFRACBeam::remove_beam), or of every relaxation of
   fix hfrac/relax that reached its tolerance, derives from this as well:
   - beam_removed() is called on every rank, in removal order, right after the removal;
   - relaxed(k) is called on every rank after the k-th relaxation of one sequence (k = 0:
     the first, under the loads of the step or of the last break) has reached tol; it returns
     true when the listener changed the loads it applies (fix hfrac/flow: pressures solved
     again at the new geometry), and fix hfrac/relax then relaxes again and calls it with
     k + 1. A listener that cannot converge stops the run with its own message.
------------------------------------------------------------------------- */

#ifndef LMP_HFRAC_LISTENER_H
#define LMP_HFRAC_LISTENER_H

#include "fix.h"
#include "lmptype.h"
#include "modify.h"

#include <vector>

namespace LAMMPS_NS {
namespace HFRAC_NS {

  class RelaxListener {
   public:
    virtual ~RelaxListener() noexcept(false) = default;
    virtual void beam_removed(tagint lo, tagint hi) = 0;
    virtual bool relaxed(int /*k*/) { return false; }
  };

  // The linear response of the relaxed network, offered by fix hfrac/relax (method newton):
  // du = K^-1 f with K the stiffness of the last relaxation, f and du by tag (x and y of tag t
  // at 2 t and 2 t + 1, the same on every rank; rotations free, held discs fixed, entries of
  // discs that are not mobile ignored and returned as 0). Called on every rank; false where no
  // stiffness is at hand. With need, du may be returned at need's tags only (0 elsewhere).
  class Relaxer {
   public:
    virtual ~Relaxer() noexcept(false) = default;
    virtual bool linear_response(const std::vector<double> &f, std::vector<double> &du,
                                 const std::vector<tagint> *need = nullptr) = 0;
    // true if the disc with this tag is in a loose piece (no beam path to a held disc), held
    // where it came loose; the same on every rank
    virtual bool is_loose(tagint tag) const = 0;
  };

  // A load that follows the geometry within a relaxation (fix hfrac/flow's monolithic
  // relaxation: its pressures solved again at every force evaluation, so the forces it adds
  // are those of the coupled answer at the present positions). While follows() is true, fix
  // hfrac/relax (method newton) adds to each Newton step du0 = K^-1 F the response to the
  // load's linearised change along the whole step: step_force(du0, df) returns the force
  // change df with which du = du0 + K^-1 df solves (K - dF_load/du) du = F (du0 and df by tag,
  // x and y of tag t at 2 t and 2 t + 1, the same on every rank); false where it has none.
  class GeometryLoad {
   public:
    virtual ~GeometryLoad() noexcept(false) = default;
    virtual bool follows() const = 0;
    virtual bool step_force(const std::vector<double> &du0, std::vector<double> &df) = 0;
    // a relaxation with the load following stopped above its tolerance: the load is held at
    // its present values from here (follows() false) until its own rule follows again
    virtual void stop_following() = 0;
  };

  // the fix that offers the linear response and the loose pieces (fix hfrac/relax), or null
  inline Relaxer *find_relaxer(Modify *modify)
  {
    for (auto *ifix : modify->get_fix_list())
      if (auto *r = dynamic_cast<Relaxer *>(ifix)) return r;
    return nullptr;
  }

  // Springs that tie discs to fixed points (fix hfrac/confine surround). fix hfrac/relax adds
  // their forces, energy and stiffness, and a disc on a spring anchors its piece of the beam
  // graph as a held disc does. springs(): 4 entries per tag (the stiffness k, on x and y, and
  // the anchor's x, y and rotation; k = 0: no spring; k l^2 on the rotation, l the mean bond
  // length), the same on every rank; springs_version() changes whenever they do.
  class SpringSource {
   public:
    virtual ~SpringSource() noexcept(false) = default;
    virtual const std::vector<double> &springs() const = 0;
    virtual int springs_version() const = 0;
  };

}    // namespace HFRAC_NS
}    // namespace LAMMPS_NS

#endif
