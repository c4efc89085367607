/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: the listener of removed beams. A fix that must hear of every beam that
   bond_style hfrac/beam removes (BondHFRACBeam::remove_beam) derives from this as well:
   beam_removed() is called on every rank, in removal order, right after the removal.
------------------------------------------------------------------------- */

#ifndef LMP_HFRAC_BREAK_OBSERVER_H
#define LMP_HFRAC_BREAK_OBSERVER_H

#include "lmptype.h"

namespace LAMMPS_NS {
namespace HFRAC_NS {

  class BreakObserver {
   public:
    virtual ~BreakObserver() noexcept(false) = default;
    virtual void beam_removed(tagint lo, tagint hi) = 0;
  };

}    // namespace HFRAC_NS
}    // namespace LAMMPS_NS

#endif
