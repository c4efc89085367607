/* ----------------------------------------------------------------------
   HFRAC: the stress-free reference state of the disc network.
------------------------------------------------------------------------- */

#include "hfrac_reference.h"

#include "atom.h"
#include "domain.h"
#include "error.h"
#include "hfrac_beam_kernel.h"
#include "modify.h"

#include <cmath>

using namespace LAMMPS_NS;

int HFRAC_NS::reference_index(LAMMPS *lmp)
{
  int flag = -1, cols = -1;
  int index = lmp->atom->find_custom(REF_NAME, flag, cols);
  if (index < 0) {
    lmp->modify->add_fix(
        fmt::format("{} all property/atom d2_{} {} ghost yes", REF_FIX_ID, REF_NAME, REF_NCOL));
    index = lmp->atom->find_custom(REF_NAME, flag, cols);
  }
  if (index < 0 || flag != 1 || cols != REF_NCOL)
    lmp->error->all(FLERR, "HFRAC reference array {} must be a d2 array with {} columns", REF_NAME,
                    REF_NCOL);
  return index;
}

void HFRAC_NS::capture_reference(LAMMPS *lmp, int index)
{
  Atom *atom = lmp->atom;
  double **ref = atom->darray[index];
  double **x = atom->x;
  double **quat = atom->quat;
  for (int i = 0; i < atom->nlocal; i++) {
    if (ref[i][REF_SET] != 0.0) continue;
    ref[i][REF_X] = x[i][0];
    ref[i][REF_Y] = x[i][1];
    ref[i][REF_THETA] = quat ? quat_angle_z(quat[i]) : 0.0;
    ref[i][REF_SET] = 1.0;
    ref[i][REF_LX] = lmp->domain->xperiodic ? lmp->domain->xprd : 0.0;
    ref[i][REF_LY] = lmp->domain->yperiodic ? lmp->domain->yprd : 0.0;
  }
}

void HFRAC_NS::reference_delta(double **ref, int i, int j, double &dx, double &dy)
{
  dx = ref[j][REF_X] - ref[i][REF_X];
  dy = ref[j][REF_Y] - ref[i][REF_Y];
  const double lx = ref[i][REF_LX], ly = ref[i][REF_LY];
  if (lx > 0.0) dx -= lx * std::round(dx / lx);
  if (ly > 0.0) dy -= ly * std::round(dy / ly);
}
