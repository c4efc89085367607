/* ----------------------------------------------------------------------
   HFRAC: linear repulsion between discs that are not (or no longer) bonded.
   Two discs repel with k_c (d_c - d) (with a smooth onset, see law()) when closer than d_c,
   where d_c = r_i + r_j,
   or their reference distance if that is smaller: a dense packing has overlapping
   discs, and its reference state must stay stress-free when a bond breaks.
   Bonded pairs are excluded through special_bonds lj 0 1 1.
------------------------------------------------------------------------- */

#include "pair_hfrac_contact.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "hfrac_reference.h"
#include "memory.h"
#include "neigh_list.h"
#include "neighbor.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace HFRAC_NS;

/* ---------------------------------------------------------------------- */

PairHFRACContact::PairHFRACContact(LAMMPS *_lmp) :
    Pair(_lmp), kc(nullptr), ref_index(-1), max_radius(0.0), onset(1e-3)
{
  writedata = 1;
  single_enable = 1;
}

PairHFRACContact::~PairHFRACContact()
{
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
    memory->destroy(kc);
  }
}

/* ---------------------------------------------------------------------- */

double PairHFRACContact::contact_distance(int i, int j) const
{
  double dc = atom->radius[i] + atom->radius[j];
  if (ref_index >= 0) {
    double **ref = atom->darray[ref_index];
    if (ref[i][REF_SET] != 0.0 && ref[j][REF_SET] != 0.0) {
      double dx, dy;
      reference_delta(ref, i, j, dx, dy);
      dc = std::min(dc, std::sqrt(dx * dx + dy * dy));
    }
  }
  return dc;
}

/* true if discs i and j at squared distance rsq are closer than their contact distance dc. dc is
   at most r_i + r_j: most pairs of the list are farther apart than that, and are passed over
   before their reference distance is looked up (measured on the 200 x 200 vertical well:
   contact_distance was 1.9 % of the run's samples, the pair's compute 1.6 %) */
bool PairHFRACContact::touching(int i, int j, double rsq, double &dc) const
{
  const double rsum = atom->radius[i] + atom->radius[j];
  if (rsq >= rsum * rsum) return false;
  dc = contact_distance(i, j);
  return rsq < dc * dc;
}

/* ---------------------------------------------------------------------- */

void PairHFRACContact::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  double **x = atom->x;
  double **f = atom->f;
  int *type = atom->type;
  const int nlocal = atom->nlocal;
  const int newton_pair = force->newton_pair;
  double *special_lj = force->special_lj;

  const int inum = list->inum;
  int *ilist = list->ilist;
  int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;

  tagint *tag = atom->tag;
  const bool any_inert = inert && !inert->empty();
  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const int itype = type[i];
    int *jlist = firstneigh[i];
    const int jnum = numneigh[i];
    for (int jj = 0; jj < jnum; jj++) {
      int j = jlist[jj];
      if (special_lj[sbmask(j)] == 0.0) continue;
      j &= NEIGHMASK;
      if (any_inert && (is_inert(tag[i]) || is_inert(tag[j]))) continue;
      const double delx = x[i][0] - x[j][0];
      const double dely = x[i][1] - x[j][1];
      const double rsq = delx * delx + dely * dely;
      double dc;
      if (!touching(i, j, rsq, dc)) continue;
      const double r = std::sqrt(rsq);
      double energy, force, stiff;
      law(dc - r, kc[itype][type[j]], dc, energy, force, stiff);
      const double fpair = force / r;
      f[i][0] += delx * fpair;
      f[i][1] += dely * fpair;
      if (newton_pair || j < nlocal) {
        f[j][0] -= delx * fpair;
        f[j][1] -= dely * fpair;
      }
      if (evflag) ev_tally(i, j, nlocal, newton_pair, energy, 0.0, fpair, delx, dely, 0.0);
    }
  }
  if (vflag_fdotr) virial_fdotr_compute();
}

/* ---------------------------------------------------------------------- */

void PairHFRACContact::allocate()
{
  allocated = 1;
  const int np1 = atom->ntypes + 1;
  memory->create(setflag, np1, np1, "pair:setflag");
  memory->create(cutsq, np1, np1, "pair:cutsq");
  memory->create(kc, np1, np1, "pair:kc");
  for (int i = 1; i < np1; i++)
    for (int j = i; j < np1; j++) setflag[i][j] = 0;
}

/* ---------------------------------------------------------------------- */

void PairHFRACContact::settings(int narg, char **arg)
{
  int iarg = 0;
  while (iarg < narg) {
    if (strcmp(arg[iarg], "onset") == 0) {
      if (iarg + 2 > narg) utils::missing_cmd_args(FLERR, "pair_style hfrac/contact onset", error);
      onset = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (onset <= 0.0 || onset >= 1.0)
        error->all(FLERR, iarg + 2, "Pair style hfrac/contact onset must be in (0, 1), not {}",
                   onset);
      iarg += 2;
    } else
      error->all(FLERR, iarg + 1, "Unknown pair_style hfrac/contact keyword {}", arg[iarg]);
  }
}

/* ----------------------------------------------------------------------
   pair_coeff I J kc
------------------------------------------------------------------------- */

void PairHFRACContact::coeff(int narg, char **arg)
{
  if (narg != 3)
    error->all(FLERR, "Pair_coeff hfrac/contact needs: I J kc (got {} arguments)", narg);
  if (!allocated) allocate();

  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);
  const double k = utils::numeric(FLERR, arg[2], false, lmp);
  if (!(k >= 0.0 && k <= 1e12))
    error->all(FLERR, 2, "Pair_coeff hfrac/contact kc must lie in [0, 1e12], not {}", k);

  int count = 0;
  for (int i = ilo; i <= ihi; i++)
    for (int j = std::max(jlo, i); j <= jhi; j++) {
      kc[i][j] = k;
      setflag[i][j] = 1;
      count++;
    }
  if (count == 0) error->all(FLERR, "Pair_coeff hfrac/contact matched no atom type pair");
}

/* ---------------------------------------------------------------------- */

void PairHFRACContact::init_style()
{
  if (domain->dimension != 2)
    error->all(FLERR, "Pair style hfrac/contact requires dimension 2 (3d is not implemented)");
  if (!atom->radius_flag) error->all(FLERR, "Pair style hfrac/contact requires per-atom radius");
  if (atom->molecular != Atom::ATOMIC &&
      (force->special_lj[1] != 0.0 || force->special_lj[2] != 1.0 || force->special_lj[3] != 1.0 ||
       force->special_coul[1] != 1.0 || force->special_coul[2] != 1.0 ||
       force->special_coul[3] != 1.0))
    error->all(FLERR,
               "Pair style hfrac/contact requires special_bonds lj 0 1 1 coul 1 1 1 so "
               "that bonded discs feel only their beam and broken ones become contacts");

  ref_index = reference_index(lmp);
  capture_reference(lmp, ref_index);

  double rmax = 0.0;
  for (int i = 0; i < atom->nlocal; i++) rmax = std::max(rmax, atom->radius[i]);
  MPI_Allreduce(&rmax, &max_radius, 1, MPI_DOUBLE, MPI_MAX, world);
  neighbor->add_request(this);
}

/* ---------------------------------------------------------------------- */

double PairHFRACContact::init_one(int i, int j)
{
  if (setflag[i][j] == 0) kc[i][j] = 0.5 * (kc[i][i] + kc[j][j]);
  kc[j][i] = kc[i][j];
  return 2.0 * max_radius;
}

/* ---------------------------------------------------------------------- */

void PairHFRACContact::write_restart_settings(FILE *fp)
{
  fwrite(&onset, sizeof(double), 1, fp);
}

void PairHFRACContact::read_restart_settings(FILE *fp)
{
  if (comm->me == 0) utils::sfread(FLERR, &onset, sizeof(double), 1, fp, nullptr, error);
  MPI_Bcast(&onset, 1, MPI_DOUBLE, 0, world);
}

void PairHFRACContact::write_restart(FILE *fp)
{
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      fwrite(&setflag[i][j], sizeof(int), 1, fp);
      if (setflag[i][j]) fwrite(&kc[i][j], sizeof(double), 1, fp);
    }
}

void PairHFRACContact::read_restart(FILE *fp)
{
  allocate();
  const int me = comm->me;
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      if (me == 0) utils::sfread(FLERR, &setflag[i][j], sizeof(int), 1, fp, nullptr, error);
      MPI_Bcast(&setflag[i][j], 1, MPI_INT, 0, world);
      if (setflag[i][j]) {
        if (me == 0) utils::sfread(FLERR, &kc[i][j], sizeof(double), 1, fp, nullptr, error);
        MPI_Bcast(&kc[i][j], 1, MPI_DOUBLE, 0, world);
      }
    }
}

void PairHFRACContact::write_data(FILE *fp)
{
  for (int i = 1; i <= atom->ntypes; i++) fmt::print(fp, "{} {:.17g}\n", i, kc[i][i]);
}

void PairHFRACContact::write_data_all(FILE *fp)
{
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) fmt::print(fp, "{} {} {:.17g}\n", i, j, kc[i][j]);
}

/* ---------------------------------------------------------------------- */

double PairHFRACContact::single(int i, int j, int itype, int jtype, double rsq,
                                double /*factor_coul*/, double factor_lj, double &fforce)
{
  fforce = 0.0;
  if (factor_lj == 0.0 || is_inert(atom->tag[i]) || is_inert(atom->tag[j])) return 0.0;
  const double dc = contact_distance(i, j);
  if (rsq >= dc * dc) return 0.0;
  const double r = std::sqrt(rsq);
  double energy, force, stiff;
  law(dc - r, kc[itype][jtype], dc, energy, force, stiff);
  fforce = force / r;
  return energy;
}
