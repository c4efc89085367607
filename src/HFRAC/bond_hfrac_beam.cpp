/* ----------------------------------------------------------------------
   HFRAC: rotational elastic beam bond of Huang, Mattson and Podgornay (eqs. 1-3).
   Forces and torques are the exact derivatives of the energy reported; see
   hfrac_beam_kernel.h and doc/bond_hfrac_beam.rst.
------------------------------------------------------------------------- */

#include "bond_hfrac_beam.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix.h"
#include "force.h"
#include "hfrac_beam_kernel.h"
#include "hfrac_listener.h"
#include "hfrac_reference.h"
#include "memory.h"
#include "modify.h"
#include "neighbor.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

using namespace LAMMPS_NS;
using namespace HFRAC_NS;

static constexpr int NEXTRA = 7;    // single(): strain, phi_i, phi_j, tau, kn, epsc, phic
enum { STREAM_KN = 0, STREAM_EPSC, STREAM_PHIC };

/* ---------------------------------------------------------------------- */

BondHFRACBeam::BondHFRACBeam(LAMMPS *_lmp) :
    Bond(_lmp), kn_mean(nullptr), kn_sd(nullptr), ratio(nullptr), epsc_mean(nullptr),
    epsc_sd(nullptr), phic_mean(nullptr), phic_sd(nullptr), Phi(nullptr), seed(nullptr),
    d0_radii(0), compression(0), ref_index(-1), max_length(0.0), cache_ncalls(-1)
{
  writedata = 1;
  partial_flag = 1;
  single_extra = NEXTRA;
  svector = new double[NEXTRA];
  // the reference array must exist before read_data can fill it from a data file
  ref_index = reference_index(lmp);
}

/* ---------------------------------------------------------------------- */

BondHFRACBeam::~BondHFRACBeam()
{
  delete[] svector;
  svector = nullptr;
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(kn_mean);
    memory->destroy(kn_sd);
    memory->destroy(ratio);
    memory->destroy(epsc_mean);
    memory->destroy(epsc_sd);
    memory->destroy(phic_mean);
    memory->destroy(phic_sd);
    memory->destroy(Phi);
    memory->destroy(seed);
  }
}

/* ---------------------------------------------------------------------- */

void BondHFRACBeam::beam_input(int i1, int i2, int type, BeamInput &in, int &lo, int &hi)
{
  tagint *tag = atom->tag;
  lo = i1;
  hi = i2;
  if (tag[i2] < tag[i1]) {
    lo = i2;
    hi = i1;
  }
  double **x = atom->x;
  double **ref = atom->darray[ref_index];
  double **quat = atom->quat;

  double dx0, dy0;
  reference_delta(ref, lo, hi, dx0, dy0);
  in.ux0 = dx0;
  in.uy0 = dy0;
  in.d0 = d0_radii ? atom->radius[lo] + atom->radius[hi] : std::sqrt(dx0 * dx0 + dy0 * dy0);
  in.rx = x[hi][0] - x[lo][0];
  in.ry = x[hi][1] - x[lo][1];
  in.dth_i = quat_angle_z(quat[lo]) - ref[lo][REF_THETA];
  in.dth_j = quat_angle_z(quat[hi]) - ref[hi][REF_THETA];

  const uint64_t s = (uint64_t) seed[type];
  const uint64_t tlo = (uint64_t) tag[lo], thi = (uint64_t) tag[hi];
  in.c.kn = hash_positive_gaussian(s, tlo, thi, STREAM_KN, kn_mean[type], kn_sd[type]);
  in.c.ks = ratio[type] * in.c.kn;
  in.c.Phi = Phi[type];
  in.epsc = hash_positive_gaussian(s, tlo, thi, STREAM_EPSC, epsc_mean[type], epsc_sd[type]);
  in.phic = hash_positive_gaussian(s, tlo, thi, STREAM_PHIC, phic_mean[type], phic_sd[type]);
}

double BondHFRACBeam::overload(const BeamInput &in, const BeamResult &res) const
{
  return beam_overload(res, in.epsc, in.phic, compression != 0);
}

void BondHFRACBeam::bond_input(int n, BeamInput &in, int &lo, int &hi)
{
  int **bondlist = neighbor->bondlist;
  if (cache_ncalls != neighbor->ncalls || (int) cache.size() != neighbor->nbondlist) {
    // A rebuilt list mostly holds the same bonds in the same order, less a removed one: take
    // the entries of the old cache where the bonds match (measured: the rebuilds after each
    // break were 5-10 % of the tension test), compute the others.
    std::vector<HFRAC_NS::BeamInput> old;
    std::vector<CacheKey> old_key;
    old.swap(cache);
    old_key.swap(cache_key);
    cache.resize(neighbor->nbondlist);
    cache_key.resize(neighbor->nbondlist);
    tagint *tag = atom->tag;
    size_t o = 0;
    for (int k = 0; k < neighbor->nbondlist; k++) {
      const int a = bondlist[k][0], b = bondlist[k][1], type = bondlist[k][2];
      cache_key[k] = {std::min(tag[a], tag[b]), std::max(tag[a], tag[b]), type};
      if (type <= 0) continue;
      if (o < old.size() && old_key[o] == cache_key[k]) {
        cache[k] = old[o++];
      } else if (o + 1 < old.size() && old_key[o + 1] == cache_key[k]) {
        cache[k] = old[o + 1];
        o += 2;
      } else {
        beam_input(a, b, type, cache[k], lo, hi);
      }
    }
    cache_ncalls = neighbor->ncalls;
  }
  int i1 = bondlist[n][0], i2 = bondlist[n][1];
  lo = i1;
  hi = i2;
  if (atom->tag[i2] < atom->tag[i1]) {
    lo = i2;
    hi = i1;
  }
  in = cache[n];
  double **x = atom->x;
  in.rx = x[hi][0] - x[lo][0];
  in.ry = x[hi][1] - x[lo][1];
  in.dth_i = rotation[lo];
  in.dth_j = rotation[hi];
}

void BondHFRACBeam::prepare_rotations()
{
  const int nall = atom->nlocal + atom->nghost;
  double **quat = atom->quat;
  double **ref = atom->darray[ref_index];
  rotation.resize(nall);
  for (int i = 0; i < nall; i++) rotation[i] = quat_angle_z(quat[i]) - ref[i][REF_THETA];
}

double BondHFRACBeam::evaluate(int n, BeamResult &res, int &lo, int &hi)
{
  BeamInput in;
  bond_input(n, in, lo, hi);
  beam_kernel(in.rx, in.ry, in.d0, in.ux0, in.uy0, in.dth_i, in.dth_j, in.c, res);
  return overload(in, res);
}

// means over bond types, weighted equally: scales for the relaxation's residual
double BondHFRACBeam::mean_kn() const
{
  double s = 0.0;
  for (int i = 1; i <= atom->nbondtypes; i++) s += kn_mean[i];
  return s / atom->nbondtypes;
}

double BondHFRACBeam::mean_epsc() const
{
  double s = 0.0;
  for (int i = 1; i <= atom->nbondtypes; i++) s += epsc_mean[i];
  return s / atom->nbondtypes;
}

/* ---------------------------------------------------------------------- */

void BondHFRACBeam::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  double **x = atom->x;
  double **f = atom->f;
  double **torque = atom->torque;
  int **bondlist = neighbor->bondlist;
  const int nbondlist = neighbor->nbondlist;
  const int nlocal = atom->nlocal;
  const int newton_bond = force->newton_bond;
  BeamResult res;
  int lo, hi;

  prepare_rotations();
  for (int n = 0; n < nbondlist; n++) {
    const int type = bondlist[n][2];
    if (type <= 0) continue;
    evaluate(n, res, lo, hi);

    if (newton_bond || lo < nlocal) {
      f[lo][0] -= res.f_j[0];
      f[lo][1] -= res.f_j[1];
      torque[lo][2] += res.t_i;
    }
    if (newton_bond || hi < nlocal) {
      f[hi][0] += res.f_j[0];
      f[hi][1] += res.f_j[1];
      torque[hi][2] += res.t_j;
    }
    if (evflag)
      ev_tally_xyz(lo, hi, nlocal, newton_bond, res.energy, -res.f_j[0], -res.f_j[1], 0.0,
                   x[lo][0] - x[hi][0], x[lo][1] - x[hi][1], 0.0);
  }
}

/* ----------------------------------------------------------------------
   Remove the beam tlo-thi on every rank that holds it (its bond and the pair's 1-2 special
   entry, so that the two discs now feel pair_style hfrac/contact), then tell every fix that
   listens (HFRAC_NS::RelaxListener). The neighbor lists must be rebuilt before the next force
   evaluation. As BondBPM::process_broken does for the BPM package.
------------------------------------------------------------------------- */

void BondHFRACBeam::remove_beam(tagint tlo, tagint thi)
{
  const tagint pair[2][2] = {{tlo, thi}, {thi, tlo}};
  int found = 0;
  for (auto &pr : pair) {
    const int i = atom->map(pr[0]);
    if (i < 0 || i >= atom->nlocal) continue;
    // the bond itself (stored on one atom with newton_bond on, on both with it off)
    int *nb = &atom->num_bond[i];
    for (int m = 0; m < *nb; m++)
      if (atom->bond_atom[i][m] == pr[1]) {
        atom->bond_atom[i][m] = atom->bond_atom[i][*nb - 1];
        atom->bond_type[i][m] = atom->bond_type[i][*nb - 1];
        (*nb)--;
        found = 1;
        break;
      }
    // the 1-2 special list, so that the two discs now feel the contact force
    int *ns = atom->nspecial[i];
    tagint *sp = atom->special[i];
    for (int m = 0; m < ns[0]; m++)
      if (sp[m] == pr[1]) {
        for (int k = m; k < ns[2] - 1; k++) sp[k] = sp[k + 1];
        ns[0]--;
        ns[1]--;
        ns[2]--;
        break;
      }
  }
  int fall;
  MPI_Allreduce(&found, &fall, 1, MPI_INT, MPI_MAX, world);
  if (!fall)
    error->all(FLERR, Error::NOLASTLINE, "Bond hfrac/beam could not find bond {}-{} to remove", tlo,
               thi);
  atom->nbonds--;
  // a copy: get_fix_list() rebuilds the list it returns, and a listener may call it
  const std::vector<Fix *> fixes = modify->get_fix_list();
  for (auto *ifix : fixes)
    if (auto *obs = dynamic_cast<RelaxListener *>(ifix)) obs->beam_removed(tlo, thi);
}

/* ---------------------------------------------------------------------- */

void BondHFRACBeam::allocate()
{
  allocated = 1;
  const int np1 = atom->nbondtypes + 1;
  memory->create(kn_mean, np1, "bond:kn_mean");
  memory->create(kn_sd, np1, "bond:kn_sd");
  memory->create(ratio, np1, "bond:ratio");
  memory->create(epsc_mean, np1, "bond:epsc_mean");
  memory->create(epsc_sd, np1, "bond:epsc_sd");
  memory->create(phic_mean, np1, "bond:phic_mean");
  memory->create(phic_sd, np1, "bond:phic_sd");
  memory->create(Phi, np1, "bond:Phi");
  memory->create(seed, np1, "bond:seed");
  memory->create(setflag, np1, "bond:setflag");
  for (int i = 1; i < np1; i++) setflag[i] = 0;
}

/* ----------------------------------------------------------------------
   bond_style hfrac/beam [d0 initial|radii] [compression yes|no]
------------------------------------------------------------------------- */

void BondHFRACBeam::settings(int narg, char **arg)
{
  int iarg = 0;
  while (iarg < narg) {
    if (strcmp(arg[iarg], "d0") == 0) {
      if (iarg + 2 > narg) utils::missing_cmd_args(FLERR, "bond_style hfrac/beam d0", error);
      if (strcmp(arg[iarg + 1], "initial") == 0)
        d0_radii = 0;
      else if (strcmp(arg[iarg + 1], "radii") == 0)
        d0_radii = 1;
      else
        error->all(FLERR, iarg + 2,
                   "Unknown bond_style hfrac/beam d0 value {}: use initial or radii",
                   arg[iarg + 1]);
      iarg += 2;
    } else if (strcmp(arg[iarg], "compression") == 0) {
      if (iarg + 2 > narg)
        utils::missing_cmd_args(FLERR, "bond_style hfrac/beam compression", error);
      compression = utils::logical(FLERR, arg[iarg + 1], false, lmp);
      iarg += 2;
    } else
      error->all(FLERR, iarg + 1, "Unknown bond_style hfrac/beam keyword {}", arg[iarg]);
  }
}

/* ----------------------------------------------------------------------
   bond_coeff N [kn mean sd] [ratio ks/kn] [epsc mean sd] [phic mean sd] [Phi value] [seed N]
------------------------------------------------------------------------- */

void BondHFRACBeam::coeff(int narg, char **arg)
{
  if (narg < 1) utils::missing_cmd_args(FLERR, "bond_coeff hfrac/beam", error);
  if (!allocated) allocate();

  int ilo, ihi;
  utils::bounds(FLERR, arg[0], 1, atom->nbondtypes, ilo, ihi, error);

  double kn_m = 1.0, kn_s = 0.0, ks_ratio = 0.2, ec_m = 0.003, ec_s = 0.0, pc_m = 0.005, pc_s = 0.0,
         phi_shear = 0.0;
  int seed_one = 12345;

  auto need = [&](int iarg, int n, const char *kw) {
    if (iarg + n + 1 > narg)
      utils::missing_cmd_args(FLERR, fmt::format("bond_coeff hfrac/beam {}", kw), error);
  };
  int iarg = 1;
  while (iarg < narg) {
    if (strcmp(arg[iarg], "kn") == 0) {
      need(iarg, 2, "kn");
      kn_m = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      kn_s = utils::numeric(FLERR, arg[iarg + 2], false, lmp);
      iarg += 3;
    } else if (strcmp(arg[iarg], "ratio") == 0) {
      need(iarg, 1, "ratio");
      ks_ratio = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      iarg += 2;
    } else if (strcmp(arg[iarg], "epsc") == 0) {
      need(iarg, 2, "epsc");
      ec_m = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      ec_s = utils::numeric(FLERR, arg[iarg + 2], false, lmp);
      iarg += 3;
    } else if (strcmp(arg[iarg], "phic") == 0) {
      need(iarg, 2, "phic");
      pc_m = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      pc_s = utils::numeric(FLERR, arg[iarg + 2], false, lmp);
      iarg += 3;
    } else if (strcmp(arg[iarg], "Phi") == 0) {
      need(iarg, 1, "Phi");
      phi_shear = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      iarg += 2;
    } else if (strcmp(arg[iarg], "seed") == 0) {
      need(iarg, 1, "seed");
      seed_one = utils::inumeric(FLERR, arg[iarg + 1], false, lmp);
      iarg += 2;
    } else
      error->all(FLERR, iarg, "Unknown bond_coeff hfrac/beam keyword {}", arg[iarg]);
  }

  // finite and in a range where the beam is a beam and double precision holds its forces:
  // a spread above the mean would make the redrawn positive Gaussian another distribution, and
  // k_s/k_n or Phi beyond 1e3 makes the tangent too ill-conditioned for 16 digits
  const std::pair<const char *, double> values[] = {
      {"kn mean", kn_m}, {"kn sd", kn_s},     {"ratio", ks_ratio}, {"epsc mean", ec_m},
      {"epsc sd", ec_s}, {"phic mean", pc_m}, {"phic sd", pc_s},   {"Phi", phi_shear}};
  for (auto &[name, v] : values)
    if (!std::isfinite(v))
      error->all(FLERR, "bond_coeff hfrac/beam {} must be finite, not {}", name, v);
  if (kn_m <= 0.0 || kn_m > 1e12)
    error->all(FLERR, "bond_coeff hfrac/beam kn mean must lie in (0, 1e12], not {}", kn_m);
  if (kn_s > kn_m || ec_s > ec_m || pc_s > pc_m)
    error->all(FLERR, "bond_coeff hfrac/beam standard deviations must not exceed their means");
  if (ks_ratio > 1e3)
    error->all(FLERR, "bond_coeff hfrac/beam ratio must be <= 1e3, not {}", ks_ratio);
  if (phi_shear > 1e3)
    error->all(FLERR, "bond_coeff hfrac/beam Phi must be <= 1e3, not {}", phi_shear);
  if (ec_m >= 1.0) error->all(FLERR, "bond_coeff hfrac/beam epsc mean must be < 1, not {}", ec_m);
  if (kn_s < 0.0 || ec_s < 0.0 || pc_s < 0.0)
    error->all(FLERR, "bond_coeff hfrac/beam standard deviations must be >= 0");
  if (ks_ratio < 0.0)
    error->all(FLERR, "bond_coeff hfrac/beam ratio must be >= 0, not {}", ks_ratio);
  if (ec_m <= 0.0) error->all(FLERR, "bond_coeff hfrac/beam epsc mean must be > 0, not {}", ec_m);
  if (pc_m <= 0.0) error->all(FLERR, "bond_coeff hfrac/beam phic mean must be > 0, not {}", pc_m);
  if (phi_shear < 0.0)
    error->all(FLERR, "bond_coeff hfrac/beam Phi must be >= 0, not {}", phi_shear);
  if (seed_one <= 0) error->all(FLERR, "bond_coeff hfrac/beam seed must be > 0, not {}", seed_one);

  for (int i = ilo; i <= ihi; i++) {
    kn_mean[i] = kn_m;
    kn_sd[i] = kn_s;
    ratio[i] = ks_ratio;
    epsc_mean[i] = ec_m;
    epsc_sd[i] = ec_s;
    phic_mean[i] = pc_m;
    phic_sd[i] = pc_s;
    Phi[i] = phi_shear;
    seed[i] = seed_one;
    setflag[i] = 1;
  }
}

/* ---------------------------------------------------------------------- */

void BondHFRACBeam::init_style()
{
  if (domain->dimension != 2)
    error->all(FLERR, "Bond style hfrac/beam requires dimension 2 (3d is not implemented)");
  if (!atom->quat_flag || !atom->radius_flag || !atom->torque_flag)
    error->all(FLERR, "Bond style hfrac/beam requires atom style bpm/sphere");
  if (comm->ghost_velocity == 0)
    error->all(FLERR, "Bond style hfrac/beam requires comm_modify vel yes (ghost rotations)");

  // a disc of no size has no area for the pressure force and no contact distance
  tagint bad = 0, anybad;    // the highest tag with a bad radius
  for (int i = 0; i < atom->nlocal; i++)
    if (!(atom->radius[i] > 0.0) || !std::isfinite(atom->radius[i]))
      bad = std::max(bad, atom->tag[i]);
  MPI_Allreduce(&bad, &anybad, 1, MPI_LMP_TAGINT, MPI_MAX, world);
  if (anybad) {
    const int i = atom->map(anybad);
    double r = (i >= 0 && i < atom->nlocal) ? atom->radius[i] : 0.0, rall;
    MPI_Allreduce(&r, &rall, 1, MPI_DOUBLE, MPI_SUM, world);
    error->all(FLERR, "Bond style hfrac/beam: atom {} has radius {}; radii must be > 0 and finite",
               anybad, rall);
  }

  ref_index = reference_index(lmp);
  capture_reference(lmp, ref_index);
  cache_ncalls = -1;

  // longest bond, for equilibrium_distance() (communication cutoff estimate)
  double dmax = 0.0;
  double **x = atom->x;
  for (int i = 0; i < atom->nlocal; i++)
    for (int m = 0; m < atom->num_bond[i]; m++) {
      if (atom->bond_type[i][m] <= 0) continue;
      const int j = atom->map(atom->bond_atom[i][m]);
      if (j < 0) continue;
      double dx = x[j][0] - x[i][0], dy = x[j][1] - x[i][1], dz = 0.0;
      domain->minimum_image(dx, dy, dz);
      dmax = std::max(dmax, std::sqrt(dx * dx + dy * dy));
    }
  MPI_Allreduce(&dmax, &max_length, 1, MPI_DOUBLE, MPI_MAX, world);
}

/* ---------------------------------------------------------------------- */

double BondHFRACBeam::equilibrium_distance(int /*type*/)
{
  return max_length > 0.0 ? max_length : 1.0;
}

/* ---------------------------------------------------------------------- */

void BondHFRACBeam::write_restart(FILE *fp)
{
  const int n = atom->nbondtypes + 1;
  write_restart_settings(fp);
  fwrite(&kn_mean[1], sizeof(double), n - 1, fp);
  fwrite(&kn_sd[1], sizeof(double), n - 1, fp);
  fwrite(&ratio[1], sizeof(double), n - 1, fp);
  fwrite(&epsc_mean[1], sizeof(double), n - 1, fp);
  fwrite(&epsc_sd[1], sizeof(double), n - 1, fp);
  fwrite(&phic_mean[1], sizeof(double), n - 1, fp);
  fwrite(&phic_sd[1], sizeof(double), n - 1, fp);
  fwrite(&Phi[1], sizeof(double), n - 1, fp);
  fwrite(&seed[1], sizeof(int), n - 1, fp);
}

void BondHFRACBeam::read_restart(FILE *fp)
{
  read_restart_settings(fp);
  allocate();
  const int n = atom->nbondtypes;
  double *dv[] = {kn_mean, kn_sd, ratio, epsc_mean, epsc_sd, phic_mean, phic_sd, Phi};
  for (double *v : dv) {
    if (comm->me == 0) utils::sfread(FLERR, &v[1], sizeof(double), n, fp, nullptr, error);
    MPI_Bcast(&v[1], n, MPI_DOUBLE, 0, world);
  }
  if (comm->me == 0) utils::sfread(FLERR, &seed[1], sizeof(int), n, fp, nullptr, error);
  MPI_Bcast(&seed[1], n, MPI_INT, 0, world);
  for (int i = 1; i <= n; i++) setflag[i] = 1;
}

void BondHFRACBeam::write_restart_settings(FILE *fp)
{
  fwrite(&d0_radii, sizeof(int), 1, fp);
  fwrite(&compression, sizeof(int), 1, fp);
}

void BondHFRACBeam::read_restart_settings(FILE *fp)
{
  // The constructor made an empty reference fix; remove it so that init_style() makes it anew
  // once read_restart has stored the per-atom fix data, which then restores the reference.
  if (modify->get_fix_by_id(REF_FIX_ID)) modify->delete_fix(REF_FIX_ID);
  ref_index = -1;

  if (comm->me == 0) {
    utils::sfread(FLERR, &d0_radii, sizeof(int), 1, fp, nullptr, error);
    utils::sfread(FLERR, &compression, sizeof(int), 1, fp, nullptr, error);
  }
  MPI_Bcast(&d0_radii, 1, MPI_INT, 0, world);
  MPI_Bcast(&compression, 1, MPI_INT, 0, world);
}

void BondHFRACBeam::write_data(FILE *fp)
{
  for (int i = 1; i <= atom->nbondtypes; i++)
    fmt::print(fp,
               "{} kn {:.17g} {:.17g} ratio {:.17g} epsc {:.17g} {:.17g} phic {:.17g} {:.17g} "
               "Phi {:.17g} seed {}\n",
               i, kn_mean[i], kn_sd[i], ratio[i], epsc_mean[i], epsc_sd[i], phic_mean[i],
               phic_sd[i], Phi[i], seed[i]);
}

/* ---------------------------------------------------------------------- */

double BondHFRACBeam::single(int type, double /*rsq*/, int i, int j, double &fforce)
{
  BeamInput in;
  BeamResult res;
  int lo, hi;
  beam_input(i, j, type, in, lo, hi);
  beam_kernel(in.rx, in.ry, in.d0, in.ux0, in.uy0, in.dth_i, in.dth_j, in.c, res);
  const double tau = overload(in, res);
  // force on i is fforce * (x_i - x_j): the normal part of the beam force
  fforce = -res.fn / res.d;
  svector[0] = res.strain;
  svector[1] = (lo == i) ? res.phi_i : res.phi_j;
  svector[2] = (lo == i) ? res.phi_j : res.phi_i;
  svector[3] = tau;
  svector[4] = in.c.kn;
  svector[5] = in.epsc;
  svector[6] = in.phic;
  return res.energy;
}

/* ---------------------------------------------------------------------- */

void *BondHFRACBeam::extract(const char *str, int &dim)
{
  dim = 1;
  if (strcmp(str, "kn") == 0) return (void *) kn_mean;
  if (strcmp(str, "Phi") == 0) return (void *) Phi;
  dim = 0;
  if (strcmp(str, "compression") == 0) return (void *) &compression;
  return nullptr;
}
