/* ----------------------------------------------------------------------
   HFRAC: quasi-static relaxation and one-beam-at-a-time breaking.

   Relaxation moves the discs of the fix group (positions and rotations; the other
   discs are held where they are, e.g. by fix move) until every force and torque is
   below tol times a typical breaking force f_ref = k_n d eps_c (torques: f_ref d),
   using LAMMPS's own force computation, communication and reneighboring.

   method newton (default): Newton iterations on the exact tangent stiffness of the
     beams (hfrac_beam_kernel.h) and contacts. The elements are gathered to rank 0,
     which assembles the sparse matrix in a fixed pattern and solves with conjugate
     gradients preconditioned by a sparse LDL^T factorisation (Eigen) that rank-one
     modifications keep close to the matrix: a removed beam, and each element that
     changed since the factorisation, is replaced in the factor in a fraction of a
     triangular solve. Shortcut (documented): the linear solve is serial on rank 0.
   Load steps: a predictor starts each from the last step's increment; with rewind, a step
     that overloads a beam is cut back to the load at which the first beam fails.
   method fire, cg: force-only baselines (FIRE of Bitzek et al. 2006, Polak-Ribiere
     CG with a secant line search), fully parallel.
------------------------------------------------------------------------- */

#include "fix_hfrac_relax.h"

#include "atom.h"
#include "bond_hfrac_beam.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix_store_atom.h"
#include "force.h"
#include "group.h"
#include "hfrac_beam_kernel.h"
#include "hfrac_listener.h"
#include "hfrac_newton.h"
#include "input.h"
#include "math_const.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "pair.h"
#include "pair_hfrac_contact.h"
#include "platform.h"
#include "update.h"
#include "variable.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;
using MathConst::MY_PI;
using namespace HFRAC_NS;

static constexpr int NVECTOR = 11;
static constexpr double REGULARISE = 1e-10;
/* An element whose block moved by more than TRACK x k_n, or by more than TRACK_REL of its own
   largest entry (a light contact, whose stiffness grows from zero), from the one in the
   factor is replaced there; once the modifications of one assembly have cost as much as a
   factorisation would, the matrix is factorised anew instead. Measured (tension test, one run
   each, while K was still filled from the new elements): TRACK 3e-3 takes 4.1 s against 4.6 s at 1e-3 and 4.3-4.5 s at 1e-2 and above; a
   20 x 40 compression test 8.6 s against 18 s. Without TRACK_REL, a matrix filled from the
   factor's elements (see relax_newton) made the coupled well test stall next to discs that
   lost their beams; with TRACK_REL from 3e-3 to 3e-2 it gives the same 13 beams as an
   exact solve. */
static constexpr double TRACK = 3e-3;    // TRACK_REL: hfrac_newton.h
/* Newton's globalisation: halvings of a Newton step before damped steps are tried, the
   halvings of each damped step, and the range of the damping factor mu */
static constexpr int NHALF = 11, NHALF_DAMPED = 4, NHALF_ASCENT = 2;
static constexpr double MU0 = 1e-4, MU_MAX = 1e4;
/* Creeping Newton steps: after NCREEP accepted Newton steps in a row that each lowered the
   residual by less than 1 - CREEP, the next iteration takes damped steps (judged by the
   potential) first, as after a Newton step that found no decrease. Measured on the vertical
   well of examples/vertical_well at K_m 0.1 (vertical.py --Km 0.1, lowvisc, packing seed 7,
   60 x 60, step 7, after 74 breaks in the step): the Newton steps crept at residual 0.53 (the
   disc of the largest residual held by 2 beams under a pressure force of 2.45 f_ref, each
   step 0.01-0.3 % lower, the steps cut by the line search) and the relaxation needed 259
   iterations; with this rule 81. The examples' references rerun with it are unchanged (doc:
   Creeping steps). */
static constexpr int NCREEP = 3;
static constexpr double CREEP = 0.99;
// energy line search: sufficient decrease, and the relative size of the potential's terms below
// which a decrease is their rounding (the sum of squares judges then)
static constexpr double ARMIJO = 1e-4, ENERGY_ROUND = 1e-12;
static constexpr double TOL_MIN = 1e-12;    // smallest tol: 100 x the rounding of the forces

/* ---------------------------------------------------------------------- */

FixHFRACRelax::FixHFRACRelax(LAMMPS *_lmp, int narg, char **arg) :
    Fix(_lmp, narg, arg), logname(nullptr), logfp(nullptr), halt_name(nullptr), halt_var(-1),
    halted(false), beam(nullptr), contact(nullptr), solver(nullptr), reneighbor_next(false),
    fscale(1.0), lscale(1.0), nmobile(0), store(nullptr), id_store(nullptr), have_prev(false),
    have_incr(false), natoms_prev(0), pending(false), end_tau(2.0), last_tau(0.0), step_lambda(1.0),
    nbroken(0), step_breaks(0), step_relax(0), step_iter(0), step_linear(0), step_factor(0),
    last_iter(0), step_couple(0), last_residual(0.0), worst_tag(0), nloose(0), graph_built(false),
    stalled(false), ndamped(0), nflipped(0), ncreeping(0), nstale(0), norm2(0.0), unbalanced(false),
    nunbalanced(0), sym_groupbit(0), sym_dir(0)
{
  method = NEWTON;
  tether = 0.0;
  loose_free = false;
  spring_assemble = false;
  breakflag = 1;
  maxiter = -1;
  maxbreak = 1000000000;
  setupflag = 1;
  refactor_iters = 30;
  predictflag = 1;
  rewindflag = 0;
  unconverged_error = 1;
  tol = 1e-6;
  dtmax = 0.0;

  int iarg = 3;
  while (iarg < narg) {
    auto need = [&](const char *kw) {
      if (iarg + 2 > narg)
        utils::missing_cmd_args(FLERR, fmt::format("fix hfrac/relax {}", kw), error);
    };
    if (strcmp(arg[iarg], "tol") == 0) {
      need("tol");
      tol = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      // forces carry a rounding error of about 1e-14 f_ref: a tolerance below it is never met
      if (!(tol >= TOL_MIN && tol < 1.0))
        error->all(FLERR, iarg + 1, "Fix hfrac/relax tol must lie in [{}, 1), not {}", TOL_MIN,
                   tol);
    } else if (strcmp(arg[iarg], "method") == 0) {
      need("method");
      if (strcmp(arg[iarg + 1], "newton") == 0)
        method = NEWTON;
      else if (strcmp(arg[iarg + 1], "fire") == 0)
        method = FIRE;
      else if (strcmp(arg[iarg + 1], "cg") == 0)
        method = CG;
      else
        error->all(FLERR, iarg + 1, "Unknown fix hfrac/relax method {}: use newton, fire or cg",
                   arg[iarg + 1]);
    } else if (strcmp(arg[iarg], "maxiter") == 0) {
      need("maxiter");
      maxiter = utils::inumeric(FLERR, arg[iarg + 1], false, lmp);
      if (maxiter < 1) error->all(FLERR, iarg + 1, "Fix hfrac/relax maxiter must be >= 1");
    } else if (strcmp(arg[iarg], "break") == 0) {
      need("break");
      breakflag = utils::logical(FLERR, arg[iarg + 1], false, lmp);
    } else if (strcmp(arg[iarg], "maxbreak") == 0) {
      need("maxbreak");
      maxbreak = utils::inumeric(FLERR, arg[iarg + 1], false, lmp);
      if (maxbreak < 0) error->all(FLERR, iarg + 1, "Fix hfrac/relax maxbreak must be >= 0");
    } else if (strcmp(arg[iarg], "setup") == 0) {
      need("setup");
      setupflag = utils::logical(FLERR, arg[iarg + 1], false, lmp);
    } else if (strcmp(arg[iarg], "predict") == 0) {
      need("predict");
      predictflag = utils::logical(FLERR, arg[iarg + 1], false, lmp);
    } else if (strcmp(arg[iarg], "rewind") == 0) {
      need("rewind");
      rewindflag = utils::logical(FLERR, arg[iarg + 1], false, lmp);
    } else if (strcmp(arg[iarg], "refactor") == 0) {
      need("refactor");
      refactor_iters = utils::inumeric(FLERR, arg[iarg + 1], false, lmp);
      if (refactor_iters < 1) error->all(FLERR, iarg + 1, "Fix hfrac/relax refactor must be >= 1");
    } else if (strcmp(arg[iarg], "dtmax") == 0) {
      need("dtmax");
      dtmax = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (dtmax <= 0.0) error->all(FLERR, iarg + 1, "Fix hfrac/relax dtmax must be > 0");
    } else if (strcmp(arg[iarg], "unconverged") == 0) {
      need("unconverged");
      if (strcmp(arg[iarg + 1], "error") == 0)
        unconverged_error = 1;
      else if (strcmp(arg[iarg + 1], "continue") == 0)
        unconverged_error = 0;
      else
        error->all(FLERR, iarg + 1,
                   "Unknown fix hfrac/relax unconverged value {}: use error or continue",
                   arg[iarg + 1]);
    } else if (strcmp(arg[iarg], "loose") == 0) {
      need("loose");
      loose_free = false;
      if (strcmp(arg[iarg + 1], "hold") == 0) {
        tether = 0.0;
      } else if (strcmp(arg[iarg + 1], "free") == 0) {
        tether = 0.0;
        loose_free = true;
      } else if (strcmp(arg[iarg + 1], "tether") == 0) {
        if (iarg + 3 > narg) utils::missing_cmd_args(FLERR, "fix hfrac/relax loose tether", error);
        tether = utils::numeric(FLERR, arg[iarg + 2], false, lmp);
        if (!(tether > 0.0) || !(tether <= 1.0))
          error->all(FLERR, iarg + 2, "Fix hfrac/relax loose tether must lie in (0, 1], not {}",
                     tether);
        iarg++;
      } else
        error->all(FLERR, iarg + 1,
                   "Unknown fix hfrac/relax loose value {}: use hold, free or tether",
                   arg[iarg + 1]);
    } else if (strcmp(arg[iarg], "symmetry") == 0) {
      if (iarg + 3 > narg) utils::missing_cmd_args(FLERR, "fix hfrac/relax symmetry", error);
      const int g = group->find(arg[iarg + 1]);
      if (g < 0)
        error->all(FLERR, iarg + 1, "Fix hfrac/relax symmetry group {} does not exist",
                   arg[iarg + 1]);
      sym_groupbit = group->bitmask[g];
      if (strcmp(arg[iarg + 2], "x") == 0)
        sym_dir = 0;
      else if (strcmp(arg[iarg + 2], "y") == 0)
        sym_dir = 1;
      else
        error->all(FLERR, iarg + 2, "Fix hfrac/relax symmetry direction must be x or y, not {}",
                   arg[iarg + 2]);
      iarg += 1;
    } else if (strcmp(arg[iarg], "halt") == 0) {
      need("halt");
      if (strncmp(arg[iarg + 1], "v_", 2) != 0 || !arg[iarg + 1][2])
        error->all(FLERR, iarg + 1, "Fix hfrac/relax halt needs a variable v_name, not {}",
                   arg[iarg + 1]);
      delete[] halt_name;
      halt_name = utils::strdup(arg[iarg + 1] + 2);
    } else if (strcmp(arg[iarg], "log") == 0) {
      need("log");
      delete[] logname;
      logname = utils::strdup(arg[iarg + 1]);
    } else
      error->all(FLERR, iarg, "Unknown fix hfrac/relax keyword {}", arg[iarg]);
    iarg += 2;
  }
  if (maxiter < 0) maxiter = (method == NEWTON) ? 100 : 1000000;
  if (sym_groupbit && method != NEWTON)
    error->all(FLERR, "Fix hfrac/relax symmetry requires method newton");

  scalar_flag = 1;
  vector_flag = 1;
  size_vector = NVECTOR;
  global_freq = 1;
  extscalar = 0;
  extvector = 0;
  restart_global = 1;

  if (logname && comm->me == 0) {
    logfp = fopen(logname, "w");
    if (!logfp)
      error->one(FLERR, "Cannot open fix hfrac/relax log file {}: {}", logname,
                 utils::getsyserror());
    fmt::print(logfp, "# step tag1 tag2 tau x y strain phi broken\n");
    fflush(logfp);
  }
  if (method == NEWTON) solver = new NewtonSolver;
  for (int k = 0; k < NTIMING; k++) {
    timing[k] = 0.0;
    ntiming[k] = 0;
  }
  run_linear = run_factor = 0;
}

FixHFRACRelax::~FixHFRACRelax()
{
  // the pair style outlives this fix only in a clear or unfix (LAMMPS deletes force first)
  auto *pair = force && force->pair ? dynamic_cast<PairHFRACContact *>(force->pair) : nullptr;
  if (pair && pair->inert == &loose) pair->inert = nullptr;
  if (logfp) fclose(logfp);
  delete[] halt_name;
  delete[] logname;
  delete solver;
  if (id_store && modify->nfix) modify->delete_fix(id_store);
  delete[] id_store;
}

void FixHFRACRelax::post_constructor()
{
  if (!predictflag && !rewindflag) return;
  // per atom: state at the end of the last step (x, y, theta), its increment, and the state
  // at the full load of a step that rewind cuts back
  id_store = utils::strdup(std::string(id) + "_FIX_HFRAC_RELAX_STORE");
  store = dynamic_cast<FixStoreAtom *>(
      modify->add_fix(fmt::format("{} all STORE/ATOM 9 0 0 0", id_store)));
}

int FixHFRACRelax::setmask()
{
  return POST_FORCE;
}

/* ---------------------------------------------------------------------- */

void FixHFRACRelax::init()
{
  beam = dynamic_cast<BondHFRACBeam *>(force->bond);
  if (!beam) error->all(FLERR, "Fix hfrac/relax requires bond_style hfrac/beam");
  contact = force->pair ? dynamic_cast<PairHFRACContact *>(force->pair) : nullptr;
  if (predictflag || rewindflag) {
    store = dynamic_cast<FixStoreAtom *>(modify->get_fix_by_id(id_store));
    if (!store) error->all(FLERR, "Fix hfrac/relax could not find its fix STORE/ATOM {}", id_store);
  }
  if (force->pair && !contact)
    error->all(FLERR, "Fix hfrac/relax supports pair_style hfrac/contact only, not {}",
               force->pair_style);
  // loose free: the pair style skips the contacts of the discs this fix finds loose
  if (contact) contact->inert = loose_free ? &loose : nullptr;
  // two would call each other's post_force without end (energy_force)
  for (auto &ifix : modify->get_fix_by_style("^hfrac/relax$"))
    if (ifix != this)
      error->all(FLERR, "Only one fix hfrac/relax may be defined; fix {} is another", ifix->id);
  if (halt_name) {
    halt_var = input->variable->find(halt_name);
    if (halt_var < 0)
      error->all(FLERR, "Fix hfrac/relax halt variable {} does not exist", halt_name);
    if (!input->variable->equalstyle(halt_var))
      error->all(FLERR, "Fix hfrac/relax halt variable {} is not equal-style", halt_name);
  }
  if (domain->dimension != 2) error->all(FLERR, "Fix hfrac/relax requires dimension 2");
  if (atom->tag_enable == 0 || !atom->map_style)
    error->all(FLERR, "Fix hfrac/relax requires atom IDs and an atom map");
  if (domain->triclinic) error->all(FLERR, "Fix hfrac/relax does not support triclinic boxes");
  load = nullptr;    // a load that follows the geometry (hfrac_listener.h), the first one
  for (auto *ifix : modify->get_fix_list())
    if (auto *l = dynamic_cast<GeometryLoad *>(ifix); l && !load) load = l;
  for (auto &ifix : modify->get_fix_list())
    if (ifix != this && ifix->igroup == igroup && ifix->time_integrate)
      error->all(FLERR, "Fix hfrac/relax group must not also be integrated by fix {} {}", ifix->id,
                 ifix->style);
}

void FixHFRACRelax::setup(int vflag)
{
  // typical breaking force and bond length, for the residual
  double lsum = 0.0, nb = 0.0;
  double **x = atom->x;
  for (int i = 0; i < atom->nlocal; i++)
    for (int m = 0; m < atom->num_bond[i]; m++) {
      int j = atom->map(atom->bond_atom[i][m]);
      if (j < 0 || atom->bond_type[i][m] <= 0) continue;
      j = domain->closest_image(i, j);
      lsum += std::sqrt((x[j][0] - x[i][0]) * (x[j][0] - x[i][0]) +
                        (x[j][1] - x[i][1]) * (x[j][1] - x[i][1]));
      nb += 1.0;
    }
  double loc[2] = {lsum, nb}, tot[2];
  MPI_Allreduce(loc, tot, 2, MPI_DOUBLE, MPI_SUM, world);
  lscale = tot[1] > 0.0 ? tot[0] / tot[1] : 1.0;
  fscale = beam->mean_kn() * lscale * beam->mean_epsc();
  if (dtmax <= 0.0) dtmax = 0.4 / std::sqrt(beam->mean_kn());
  find_loose();
  if (method == NEWTON) build_mobile_index();

  step_breaks = step_relax = step_iter = step_linear = step_factor = step_couple = 0;
  if (setupflag) {
    relax_and_break(vflag);
    pending = false;    // a rewound step's beams broke just now
  }
  have_prev = have_incr = false;    // the state may have been changed between runs
  remember(false);
}

void FixHFRACRelax::post_force(int vflag)
{
  step_breaks = step_relax = step_iter = step_linear = step_factor = step_couple = 0;
  halted = false;    // also where a rewound step returns before its removals
  step_lambda = 1.0;
  if (pending) {    // the beams that the last step's load overloaded break now, at that load
    pending = false;
    step_lambda = 0.0;
    set_state(0.0);
    relax_and_break(vflag);
    remember(false);
    return;
  }
  if (predictflag) predict();
  if (rewindflag && breakflag && store && have_prev && atom->natoms == natoms_prev &&
      end_tau <= 1.0) {
    last_iter = relax();
    int64_t key;
    const double tau1 = worst_beam(key);
    if (tau1 > 1.0) {
      rewind_load(tau1);
      pending = true;
      finish_step(vflag);
      end_tau = 2.0;
      remember(true);
      return;
    }
    remember(relax_and_break(vflag, true) == 0);    // no beam overloaded: already relaxed
    return;
  }
  const int nb = relax_and_break(vflag);
  remember(nb == 0);
}

/* ----------------------------------------------------------------------
   Rewind. Between breaks the response is quasi-linear in the load, so the load at which the
   first beam reaches tau = 1 lies on the path X(lambda) = X0 + lambda (X1 - X0) between the
   state at the end of the last step (X0, all atoms, held ones included) and the relaxed state
   at this step's full load (X1). The root of max tau(lambda) = 1 is found by regula falsi
   (Illinois), relaxing at each trial lambda; the step ends at the smallest lambda found with
   max tau in (1, 1 + TAU_TOL]. Only loads applied by moving discs outside the group are cut
   back this way.
------------------------------------------------------------------------- */

void FixHFRACRelax::rewind_load(double tau1)
{
  double **x = atom->x, **a = store->astore;
  for (int i = 0; i < atom->nlocal; i++) {
    a[i][6] = x[i][0];
    a[i][7] = x[i][1];
    a[i][8] = quat_angle_z(atom->quat[i]);
  }
  // tau's error from a relaxation to tol is about 2 tol
  const double TAU_TOL = std::max(1e-9, 10.0 * tol);
  double lo = 0.0, glo = end_tau - 1.0, hi = 1.0, ghi = tau1 - 1.0, at = 1.0;
  int side = 0;
  for (int k = 0; k < 50 && ghi > TAU_TOL && hi - lo > 1e-12; k++) {
    double lam = lo - glo * (hi - lo) / (ghi - glo);
    lam = std::min(std::max(lam, lo + 1e-3 * (hi - lo)), hi - 1e-3 * (hi - lo));
    set_state(lam);
    last_iter = relax();
    at = lam;
    int64_t key;
    const double g = worst_beam(key) - 1.0;
    if (g > 0.0) {
      hi = lam;
      ghi = g;
      if (side == 1) glo *= 0.5;
      side = 1;
    } else {
      lo = lam;
      glo = g;
      if (side == -1) ghi *= 0.5;
      side = -1;
    }
  }
  if (at != hi) {
    set_state(hi);
    last_iter = relax();
  }
  step_lambda = hi;
}

// every local atom to X0 + lambda (X1 - X0) (lambda = 0: to X0)
void FixHFRACRelax::set_state(double lambda)
{
  double **x = atom->x, **a = store->astore;
  for (int i = 0; i < atom->nlocal; i++) {
    double d[3] = {0.0, 0.0, 0.0};
    double dth = 0.0;
    if (lambda != 0.0) {
      d[0] = a[i][6] - a[i][0];
      d[1] = a[i][7] - a[i][1];
      domain->minimum_image(d);
      dth = std::remainder(a[i][8] - a[i][2], 2.0 * MY_PI);
    }
    x[i][0] = a[i][0] + lambda * d[0];
    x[i][1] = a[i][1] + lambda * d[1];
    rotate(i, a[i][2] + lambda * dth - quat_angle_z(atom->quat[i]));
  }
}

/* ----------------------------------------------------------------------
   Load-step predictor. Between breaks the response to a load step is smooth, so when the held
   discs were moved by s times their increment of the last step (fix move at a constant rate:
   s = 1), the discs of the group are moved by s times their own last increment before the
   relaxation. Measured on the tension test (bench/README.md): one Newton iteration per load
   step instead of two. Not done after a step with breaks, whose increment holds the
   response to them, nor when the held discs moved otherwise or not at all (e.g. a load
   applied by forces).
------------------------------------------------------------------------- */

void FixHFRACRelax::predict()
{
  if (!store || !have_incr || atom->natoms != natoms_prev) return;
  double **x = atom->x, **a = store->astore;
  int *mask = atom->mask;
  double loc[3] = {0.0, 0.0, 0.0}, tot[3];    // h.d, d.d, h.h over the held discs
  for (int i = 0; i < atom->nlocal; i++)
    if (!(mask[i] & groupbit)) {
      double h[3] = {x[i][0] - a[i][0], x[i][1] - a[i][1], 0.0};
      domain->minimum_image(h);
      loc[0] += h[0] * a[i][3] + h[1] * a[i][4];
      loc[1] += a[i][3] * a[i][3] + a[i][4] * a[i][4];
      loc[2] += h[0] * h[0] + h[1] * h[1];
    }
  MPI_Allreduce(loc, tot, 3, MPI_DOUBLE, MPI_SUM, world);
  if (!(tot[1] > 0.0) || !(tot[2] > 0.0)) return;
  const double s = tot[0] / tot[1];
  // the held discs moved by s times their last increment, to rounding:
  // sum |h - s d|^2 = h.h - (h.d)^2 / d.d
  const double dev = tot[2] - tot[0] * s;
  if (dev > 1e-12 * tot[2] || std::fabs(s) > 2.0) return;
  for (int i = 0; i < atom->nlocal; i++)
    if (mobile(i)) {
      x[i][0] += s * a[i][3];
      x[i][1] += s * a[i][4];
      rotate(i, s * a[i][5]);
    }
}

// the state at the end of a step, and its increment over the step if valid
void FixHFRACRelax::remember(bool increment_valid)
{
  if (!store) return;
  double **x = atom->x, **a = store->astore;
  have_incr = increment_valid && have_prev && atom->natoms == natoms_prev;
  for (int i = 0; i < atom->nlocal; i++) {
    const double th = quat_angle_z(atom->quat[i]);
    if (have_incr) {
      double d[3] = {x[i][0] - a[i][0], x[i][1] - a[i][1], 0.0};
      domain->minimum_image(d);
      a[i][3] = d[0];
      a[i][4] = d[1];
      a[i][5] = std::remainder(th - a[i][2], 2.0 * MY_PI);
    }
    a[i][0] = x[i][0];
    a[i][1] = x[i][1];
    a[i][2] = th;
  }
  have_prev = true;
  natoms_prev = atom->natoms;
}

/* ---------------------------------------------------------------------- */

int FixHFRACRelax::relax_and_break(int vflag, bool relaxed)
{
  int nb = 0;
  if (!relaxed) last_iter = relax();
  bool more = false;
  halted = false;
  while (breakflag && nb < maxbreak) {
    const double t0 = platform::walltime();
    if (!(more = break_worst())) break;
    nb++;
    last_iter = relax();
    timing[T_REBREAK] += platform::walltime() - t0;
    ntiming[T_REBREAK]++;
    // halt: the state just relaxed (forces current on every disc) meets the input's end
    // rule, e.g. a stress drop within an avalanche. Tested only on states in equilibrium:
    // break_worst() removes nothing from one out of it, so the loop ends there anyway
    if (halt_var >= 0 && !unbalanced && input->variable->compute_equal(halt_var) != 0.0) {
      halted = true;
      more = true;    // beams may be left above eq. 3: the largest tau is unknown
      break;
    }
  }
  // the largest tau left, if the loop found it (else unknown: 2)
  end_tau = (breakflag && !more) ? last_tau : 2.0;
  finish_step(vflag);
  return nb;
}

void FixHFRACRelax::finish_step(int vflag)
{
  energy_force(vflag, true);    // leave forces and virial of the final state for output
  last_residual = residual();
  // velocities were scratch space of the force-only methods
  for (int i = 0; i < atom->nlocal; i++)
    if (atom->mask[i] & groupbit) {
      atom->v[i][0] = atom->v[i][1] = atom->v[i][2] = 0.0;
      atom->omega[i][0] = atom->omega[i][1] = atom->omega[i][2] = 0.0;
    }
}

int FixHFRACRelax::relax()
{
  step_relax++;
  update_springs();
  auto run_method = [&]() {
    auto once = [&]() {
      if (method == NEWTON) return relax_newton();
      if (method == FIRE) return relax_fire();
      return relax_cg();
    };
    int n = once();
    // a relaxation whose load followed the geometry (fix hfrac/flow monolithic) and stopped
    // above tol: relaxed again from there under the load held fixed, the split of the
    // listener below (doc fix_hfrac_flow: Monolithic)
    if (last_residual > tol && load && load->follows()) {
      load->stop_following();
      n += once();
    }
    return n;
  };
  int it = run_method(), last_it = it;
  // Coupling: a listener whose loads depend on the geometry (fix hfrac/flow's pressures)
  // updates them after each relaxation that reached tol; relax again under the new loads until
  // none changes them (each listener tests its own convergence and stops the run if it fails)
  for (int k = 0; last_residual <= tol; k++) {
    bool again = false;
    // a copy: get_fix_list() rebuilds the list it returns, and a listener may call it
    const std::vector<Fix *> fixes = modify->get_fix_list();
    for (auto *ifix : fixes)
      if (auto *l = dynamic_cast<RelaxListener *>(ifix)) again = l->relaxed(k) || again;
    if (!again) break;
    step_couple++;
    last_it = run_method();
    it += last_it;
  }
  step_iter += it;
  // No beam is removed from a state out of equilibrium: its worst beam would be chosen by
  // where the iteration stopped, not by the physics (and differ with the rank count)
  unbalanced = last_residual > tol;
  if (unbalanced) {
    const std::string cause = stalled ? "no Newton or damped step lowers the residual"
                                      : fmt::format("maxiter {} reached", maxiter);
    // what holds the worst disc: its beams left, and the load other fixes put on it (a disc
    // with few beams under a large dead load, fluid pressure or a confining traction, is the
    // usual cause: a load the network there cannot carry)
    double info[2] = {0.0, 0.0}, all[2];
    const int iw = atom->map(worst_tag);
    if (iw >= 0 && iw < atom->nlocal && 3 * iw + 1 < (int) fint.size()) {
      info[0] = atom->nspecial[iw][0];
      info[1] =
          std::hypot(atom->f[iw][0] - fint[3 * iw], atom->f[iw][1] - fint[3 * iw + 1]) / fscale;
    }
    MPI_Allreduce(info, all, 2, MPI_DOUBLE, MPI_MAX, world);
    // a beam end rotated by more than a radian against its chord: far beyond eq. 3's
    // threshold, where the beam's rotation wraps at pi and its energy is not continuous
    const double rot = largest_rotation();
    const std::string wrap = rot > 1.0
        ? fmt::format("; a beam end rotated by {:.3g} rad against its chord, where its energy "
                      "jumps at pi: loads far beyond what the network carries",
                      rot)
        : "";
    const std::string where = fmt::format(
        "largest on atom {}: {} beams left, external load {:.3g} f_ref{}{}", worst_tag,
        (int) all[0], all[1],
        step_breaks ? fmt::format(", after {} beams broke in this step", step_breaks) : "", wrap);
    // the iterations of the relaxation that stopped, and of the coupling's relaxations with it
    const std::string iters = it > last_it
        ? fmt::format("{} iterations ({} with the coupling's relaxations before it)", last_it, it)
        : fmt::format("{} iterations", it);
    if (unconverged_error)
      error->all(FLERR, Error::NOLASTLINE,
                 "Fix hfrac/relax: relaxation at step {} stopped at residual {:.3g} > tol {:.3g} "
                 "after {} ({}; {}); no beam is removed from a state out of equilibrium (see "
                 "doc: unconverged)",
                 update->ntimestep, last_residual, tol, iters, cause, where);
    nunbalanced++;
    if (comm->me == 0)
      error->warning(FLERR,
                     "Fix hfrac/relax stopped at residual {:.3g} > tol {:.3g} after {} ({}; "
                     "step {}, {}); no beam removed from it",
                     last_residual, tol, iters, cause, update->ntimestep, where);
  }
  return it;
}

/* ----------------------------------------------------------------------
   forces as Min::energy_force() computes them, without the minimizer fixes
------------------------------------------------------------------------- */

void FixHFRACRelax::energy_force(int vflag, bool final)
{
  const double t0 = platform::walltime();
  if (reneighbor_next || neighbor->check_distance()) {
    check_bounds();
    domain->pbc();
    if (domain->box_change) {
      domain->reset_box();
      comm->setup();
      if (neighbor->style) neighbor->setup_bins();
    }
    comm->exchange();
    comm->borders();
    neighbor->build(1);
    reneighbor_next = false;
  } else {
    comm->forward_comm();
  }
  int n = atom->nlocal;
  if (force->newton) n += atom->nghost;
  if (n) {
    memset(&atom->f[0][0], 0, 3 * n * sizeof(double));
    memset(&atom->torque[0][0], 0, 3 * n * sizeof(double));
  }
  if (force->pair) force->pair->compute(1, vflag);
  force->bond->compute(1, vflag);
  if (force->newton) comm->reverse_comm();
  // the internal energy and forces, for the energy line search (the rest is added by fixes)
  e_int = force->bond->energy + (force->pair ? force->pair->eng_vdwl : 0.0);
  if (tether > 0.0 && nloose) e_int += tether_forces();
  if (!spring.empty()) e_int += spring_forces();
  fint.resize(3 * atom->nlocal);
  for (int i = 0; i < atom->nlocal; i++) {
    fint[3 * i] = atom->f[i][0];
    fint[3 * i + 1] = atom->f[i][1];
    fint[3 * i + 2] = atom->torque[i][2];
  }
  // other force-adding fixes act in every evaluation; in the final one only those before this
  // fix, since LAMMPS itself calls the ones after it once this fix returns (over a copy:
  // get_fix_list() rebuilds the list it returns, and fix hfrac/flow's monolithic solves call it)
  const std::vector<Fix *> fixes = modify->get_fix_list();
  for (auto *ifix : fixes) {
    if (ifix == this) {
      if (final) break;
      continue;
    }
    if (ifix->setmask() & POST_FORCE) ifix->post_force(vflag);
  }

  timing[T_FORCE] += platform::walltime() - t0;
  ntiming[T_FORCE]++;
}

/* ----------------------------------------------------------------------
   The largest |phi| of the beams (the rotation of a disc against its beam's chord, in
   (-pi, pi]), over all ranks
------------------------------------------------------------------------- */

double FixHFRACRelax::largest_rotation()
{
  double rot = 0.0, all = 0.0;
  int **bondlist = neighbor->bondlist;
  beam->prepare_rotations();
  for (int n = 0; n < neighbor->nbondlist; n++) {
    if (bondlist[n][2] <= 0) continue;
    BeamInput in;
    int lo, hi;
    beam->bond_input(n, in, lo, hi);
    BeamResult out;
    beam_kernel(in.rx, in.ry, in.d0, in.ux0, in.uy0, in.dth_i, in.dth_j, in.c, out);
    rot = std::max({rot, std::fabs(out.phi_i), std::fabs(out.phi_j)});
  }
  MPI_Allreduce(&rot, &all, 1, MPI_DOUBLE, MPI_MAX, world);
  return all;
}

/* ----------------------------------------------------------------------
   Before atoms move between ranks: a disc outside a fixed side of the box (boundary f) would be
   lost there, and LAMMPS would stop with "Bond atoms missing". That happens only in a
   relaxation driven far out of the network's range by loads it cannot carry (measured: the
   paper's staggered scheme in examples/vertical_well, a boundary disc pushed out of the box):
   stop with a message that says so. (A beam stretched beyond the ghost cutoff across two
   ranks' subdomains also loses its partner; whether it does depends on the decomposition, and
   LAMMPS's own message stays.)
------------------------------------------------------------------------- */

void FixHFRACRelax::check_bounds()
{
  double **x = atom->x;
  tagint out = 0, outall;
  for (int i = 0; i < atom->nlocal && !out; i++)
    for (int d = 0; d < domain->dimension; d++)
      if ((domain->boundary[d][0] == 1 && x[i][d] < domain->boxlo[d]) ||
          (domain->boundary[d][1] == 1 && x[i][d] >= domain->boxhi[d]))
        out = atom->tag[i];
  MPI_Allreduce(&out, &outall, 1, MPI_LMP_TAGINT, MPI_MAX, world);
  if (outall)
    error->all(FLERR, Error::NOLASTLINE,
               "Fix hfrac/relax: atom {} left the box at step {}: the loads on the network are "
               "more than it can carry (in a relaxation that has not converged)",
               outall, update->ntimestep);
}

double FixHFRACRelax::residual()
{
  // largest force or torque / length over the group, and the atom that carries it; also the
  // sum of their squares (norm2, the merit of Newton's line search)
  struct {
    double r;
    int tag;
  } loc = {0.0, 0}, all;
  double **f = atom->f, **t = atom->torque;
  const double tscale = 1.0 / lscale;
  double sums[2] = {0.0, 0.0}, tot[2];    // sum of squares, non-finite count
  for (int i = 0; i < atom->nlocal; i++)
    if (mobile(i)) {
      double fx = f[i][0], fy = f[i][1], tz = t[i][2] * tscale;
      if (atom->mask[i] & sym_groupbit) {    // a mirror line holds the normal and the rotation
        (sym_dir == 0 ? fx : fy) = 0.0;
        tz = 0.0;
      }
      const double r = std::max({std::fabs(fx), std::fabs(fy), std::fabs(tz)});
      sums[0] += fx * fx + fy * fy + tz * tz;
      if (!std::isfinite(r)) sums[1] += 1.0;
      if (r > loc.r) {
        loc.r = r;
        loc.tag = (int) atom->tag[i];
      }
    }
  MPI_Allreduce(sums, tot, 2, MPI_DOUBLE, MPI_SUM, world);
  if (tot[1] > 0.0) {
    // a force that is not finite fails every comparison: find it and stop
    int bad = 0, anybad;
    for (int i = 0; i < atom->nlocal && !bad; i++)
      if (mobile(i) &&
          !(std::isfinite(f[i][0]) && std::isfinite(f[i][1]) && std::isfinite(t[i][2])))
        bad = (int) atom->tag[i];
    MPI_Allreduce(&bad, &anybad, 1, MPI_INT, MPI_MAX, world);
    error->all(FLERR, Error::NOLASTLINE,
               "Fix hfrac/relax: force or torque on atom {} is not finite at step {} (check the "
               "coefficients and the loads)",
               anybad, update->ntimestep);
  }
  norm2 = tot[0] / (fscale * fscale);
  MPI_Allreduce(&loc, &all, 1, MPI_DOUBLE_INT, MPI_MAXLOC, world);
  worst_tag = all.tag;
  return all.r / fscale;
}

void FixHFRACRelax::rotate(int i, double dtheta)
{
  double *q = atom->quat[i];
  const double th = quat_angle_z(q) + dtheta;
  q[0] = std::cos(0.5 * th);
  q[1] = q[2] = 0.0;
  q[3] = std::sin(0.5 * th);
}

/* ----------------------------------------------------------------------
   Newton
------------------------------------------------------------------------- */

void FixHFRACRelax::build_mobile_index()
{
  std::vector<tagint> mine;
  for (int i = 0; i < atom->nlocal; i++)
    if (mobile(i)) mine.push_back(atom->tag[i]);
  int nme = mine.size();
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs, 0);
  MPI_Allgather(&nme, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
  for (int p = 1; p < comm->nprocs; p++) displs[p] = displs[p - 1] + counts[p - 1];
  nmobile = displs.back() + counts.back();
  std::vector<tagint> all(nmobile);
  MPI_Allgatherv(mine.data(), nme, MPI_LMP_TAGINT, all.data(), counts.data(), displs.data(),
                 MPI_LMP_TAGINT, world);
  std::sort(all.begin(), all.end());
  mobile_index.assign(atom->map_tag_max + 1, -1);
  for (int k = 0; k < nmobile; k++) mobile_index[all[k]] = k;
  solver->have_pattern = solver->have_factor = false;
}

// per tag below n, on rank 0: 1 for a disc on the mirror line (its normal component is out of
// the system, assemble_local); empty without symmetry
std::vector<int> FixHFRACRelax::mirror_tags(tagint n)
{
  std::vector<int> loc(sym_groupbit ? n : 0, 0), sym(loc.size(), 0);
  if (!sym_groupbit) return sym;
  for (int i = 0; i < atom->nlocal; i++)
    if ((atom->mask[i] & sym_groupbit) && atom->tag[i] < n) loc[atom->tag[i]] = 1;
  MPI_Reduce(loc.data(), sym.data(), n, MPI_INT, MPI_MAX, 0, world);
  return sym;
}

bool FixHFRACRelax::linear_response(const std::vector<double> &f, std::vector<double> &du,
                                    const std::vector<tagint> *need)
{
  int ok = method == NEWTON && solver->have_pattern;
  MPI_Bcast(&ok, 1, MPI_INT, 0, world);
  if (!ok) return false;
  du.assign(f.size(), 0.0);
  const tagint ntag = std::min<tagint>(mobile_index.size(), f.size() / 2);
  std::vector<double> out(3 * nmobile, 0.0);
  const std::vector<int> sym = mirror_tags(ntag);
  int status = 0;
  if (comm->me == 0) {
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(3 * nmobile), x(3 * nmobile);
    for (tagint t = 0; t < ntag; t++) {
      const int a = mobile_index[t];
      if (a < 0) continue;
      rhs[3 * a] = f[2 * t];
      rhs[3 * a + 1] = f[2 * t + 1];
      if (!sym.empty() && sym[t]) rhs[3 * a + sym_dir] = 0.0;
    }
    if (need && solver->exact()) {
      // the factor is K's: one solve, over the reach of the loaded and the wanted dofs only
      // (hfrac_ldlt.h, solve_on), where CG would take one iteration of full solves. Measured on
      // the vertical well (examples/vertical_well): see doc, Linear response
      std::vector<int> in, want;
      std::vector<double> b;
      for (int r = 0; r < rhs.size(); r++)
        if (rhs[r] != 0.0) in.push_back(r), b.push_back(rhs[r]);
      for (tagint t : *need) {
        const int a = t >= 0 && t < ntag ? mobile_index[t] : -1;
        if (a >= 0) want.push_back(3 * a), want.push_back(3 * a + 1);
      }
      std::sort(want.begin(), want.end());
      want.erase(std::unique(want.begin(), want.end()), want.end());
      std::vector<double> xw(want.size());
      solver->ldlt.solve_on(in, b.data(), want, xw.data());
      for (size_t k = 0; k < want.size(); k++) {
        if (!std::isfinite(xw[k])) status = 1;
        out[want[k]] = xw[k];
      }
    } else {
      int nlin = 0, nfac = 0;
      status = solver->solve(rhs, x, 1e-10 * rhs.norm(), refactor_iters, nlin, nfac);
      if (status == 0 && x.allFinite())
        Eigen::Map<Eigen::VectorXd>(out.data(), 3 * nmobile) = x;
      else
        status = 1;
    }
  }
  MPI_Bcast(&status, 1, MPI_INT, 0, world);
  if (status) return false;
  MPI_Bcast(out.data(), 3 * nmobile, MPI_DOUBLE, 0, world);
  for (tagint t = 0; t < ntag; t++) {
    const int a = mobile_index[t];
    if (a < 0) continue;
    du[2 * t] = out[3 * a];
    du[2 * t + 1] = out[3 * a + 1];
  }
  return true;
}

// elements (beams and contacts) counted once over all ranks
void FixHFRACRelax::assemble_local(std::vector<double> &elems)
{
  elems.clear();
  tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  const int newton_bond = force->newton_bond;
  double el[ELEM];
  // i has the lower tag (a contact's block is the same either way round)
  auto push = [&](int i, int j, int kind) {
    if (tag[j] < tag[i]) std::swap(i, j);
    el[EL_A] = mobile_index[tag[i]];
    el[EL_B] = mobile_index[tag[j]];
    if (el[EL_A] < 0 && el[EL_B] < 0) return;
    el[EL_TLO] = tag[i];
    el[EL_THI] = tag[j];
    el[EL_KIND] = kind;
    // a disc on a mirror line: its normal coordinate and rotation are out of the system (their
    // rows and columns zero, the diagonal shift keeps K regular, the right-hand side is zero)
    const int end[2] = {i, j};
    for (int A = 0; A < 2; A++)
      if (atom->mask[end[A]] & sym_groupbit)
        for (int q : {3 * A + sym_dir, 3 * A + 2})
          for (int r = 0; r < 6; r++) el[EL_H + 6 * q + r] = el[EL_H + 6 * r + q] = 0.0;
    elems.insert(elems.end(), el, el + ELEM);
  };

  // the tethers of loose discs (loose tether) and the springs of other fixes: one diagonal
  // block per disc, on its owner (a disc on a spring is never loose: one block at most)
  const tagint nspring = spring.size() / 4;
  if ((tether > 0.0 && nloose) || nspring) {
    for (int i = 0; i < nlocal; i++) {
      const tagint t = tag[i];
      if (mobile_index[t] < 0) continue;
      double k = 0.0;
      if (tether > 0.0 && loose[t]) k = tether * beam->mean_kn();
      if (t < nspring) k += spring[4 * t];
      if (k == 0.0) continue;
      const double kr = k * lscale * lscale;
      std::fill(el, el + ELEM, 0.0);
      el[EL_A] = mobile_index[t];
      el[EL_B] = -1;
      el[EL_TLO] = el[EL_THI] = t;
      el[EL_KIND] = KIND_TETHER;
      el[EL_H + 0] = el[EL_H + 7] = k;
      el[EL_H + 14] = kr;
      if (atom->mask[i] & sym_groupbit)
        for (int q : {sym_dir, 2}) el[EL_H + 7 * q] = 0.0;
      elems.insert(elems.end(), el, el + ELEM);
    }
  }

  int **bondlist = neighbor->bondlist;
  beam->prepare_rotations();
  for (int n = 0; n < neighbor->nbondlist; n++) {
    const int type = bondlist[n][2];
    if (type <= 0) continue;
    BeamInput in;
    int lo, hi;
    beam->bond_input(n, in, lo, hi);
    if (!newton_bond && lo >= nlocal) continue;    // the bond is also on the rank owning lo
    beam_hessian(in.rx, in.ry, in.d0, in.ux0, in.uy0, in.dth_i, in.dth_j, in.c, el + EL_H);
    push(lo, hi, KIND_BEAM);
  }

  if (!contact) return;
  NeighList *list = contact->list;
  double **x = atom->x;
  int *type = atom->type;
  for (int ii = 0; ii < list->inum; ii++) {
    const int i = list->ilist[ii];
    for (int jj = 0; jj < list->numneigh[i]; jj++) {
      int j = list->firstneigh[i][jj];
      if (force->special_lj[(j >> SBBITS) & 3] == 0.0) continue;
      j &= NEIGHMASK;
      if (j >= nlocal && !force->newton_pair && tag[j] < tag[i]) continue;
      if (loose_free && (is_loose(tag[i]) || is_loose(tag[j]))) continue;    // as the pair style
      const double dx = x[j][0] - x[i][0], dy = x[j][1] - x[i][1];
      const double r2 = dx * dx + dy * dy;
      double dc;
      if (!contact->touching(i, j, r2, dc)) continue;
      // the exact Hessian of the contact energy: k n n^T - (f / r) (I - n n^T), f the repulsive
      // force. Without its (negative) geometric part Newton converged only linearly next to
      // discs held by one beam and pressed into contact (measured on in.well, packing seed 1:
      // rate 0.36, relaxations stopped at maxiter; with it, quadratic).
      double energy, force, stiff;
      const double r = std::sqrt(r2);
      contact->law(dc - r, contact->stiffness(type[i], type[j]), dc, energy, force, stiff);
      const double g = -force / r, k = (stiff - g) / r2;
      const double nn[3] = {dx * dx * k + g, dx * dy * k, dy * dy * k + g};
      std::fill(el + EL_H, el + ELEM, 0.0);
      double *H = el + EL_H;
      const int rc[2][2] = {{0, 1}, {1, 2}};
      for (int p = 0; p < 2; p++)
        for (int q = 0; q < 2; q++) {
          const double v = nn[rc[p][q]];
          H[6 * p + q] = H[6 * (3 + p) + 3 + q] = v;
          H[6 * p + 3 + q] = H[6 * (3 + p) + q] = -v;
        }
      push(i, j, KIND_CONTACT);
    }
  }
}

int FixHFRACRelax::relax_newton()
{
  const int me = comm->me, nprocs = comm->nprocs;
  std::vector<int> counts(nprocs), displs(nprocs);
  auto gather = [&](std::vector<double> &loc, std::vector<double> &glob) {
    int n = loc.size();
    MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, world);
    int total = 0;
    if (me == 0)
      for (int p = 0; p < nprocs; p++) {
        displs[p] = total;
        total += counts[p];
      }
    glob.resize(me == 0 ? total : 0);
    MPI_Gatherv(loc.data(), n, MPI_DOUBLE, glob.data(), counts.data(), displs.data(), MPI_DOUBLE, 0,
                world);
  };

  const int linear0 = step_linear, factor0 = step_factor;
  stalled = false;
  Eigen::VectorXd rhs(3 * nmobile), du(3 * nmobile);
  std::vector<double> res_loc, res_all, duvec(3 * nmobile);
  energy_force(0);
  double resid = residual();
  int it = 0;
  // The matrix is assembled anew only when convergence slows (new contacts, large rotations) or
  // a disc lost its last beam: between load steps it changes by the small strain increments
  // only, and a removed beam is subtracted from it exactly (break_worst).
  int assemble = (solver->have_pattern && !spring_assemble) ? 0 : 1;
  spring_assemble = false;
  MPI_Bcast(&assemble, 1, MPI_INT, 0, world);    // the matrix lives on rank 0
  int nslow = 0;                                 // iterations that reduced resid by < 10x
  // once a damped step was taken by the potential, every later step of this relaxation is
  // judged by it too: alternating merits cycled (measured: in.well on packing seed 3 at 10 x
  // its rate, a Newton step lowering |F|^2 and a damped one lowering Pi in turn, 400
  // iterations at residual 0.8)
  bool energy_mode = false;
  int ncreep = 0;        // Newton steps in a row that lowered the residual by less than 1 - CREEP
  bool exact = false;    // the next assembly fills K from the present elements (the tangent)
  for (; it < maxiter && resid > tol; it++) {
    const bool assembled = assemble;    // K is assembled at this iteration's state
    // residual forces and torques, and the stiffness elements, on rank 0
    res_loc.clear();
    for (int i = 0; i < atom->nlocal; i++)    // atoms may have migrated: nlocal is not constant
      if (mobile(i)) {
        const bool sym = atom->mask[i] & sym_groupbit;
        res_loc.push_back(mobile_index[atom->tag[i]]);
        res_loc.push_back(sym && sym_dir == 0 ? 0.0 : atom->f[i][0]);
        res_loc.push_back(sym && sym_dir == 1 ? 0.0 : atom->f[i][1]);
        res_loc.push_back(sym ? 0.0 : atom->torque[i][2]);
      }
    gather(res_loc, res_all);
    const double t0 = platform::walltime();
    if (assemble) {
      assemble_local(lbuf);
      gather(lbuf, gbuf);
    }

    int status = 0;
    if (me == 0) {
      for (size_t k = 0; k < res_all.size(); k += 4) {
        const int a = (int) res_all[k];
        rhs[3 * a] = res_all[k + 1];
        rhs[3 * a + 1] = res_all[k + 2];
        rhs[3 * a + 2] = res_all[k + 3];
      }
      if (assemble) {
        // elements in key order, so that the sums and the factor updates do not depend on the
        // decomposition
        const size_t nel = gbuf.size() / ELEM;
        std::vector<double> &elems = solver->elems;
        sort_elements(gbuf, elems);
        const double reg = REGULARISE * beam->mean_kn();
        // K is filled from the elements the factor holds when the factor could follow the new
        // ones: CG then converges in one iteration, and the Newton matrix differs from the
        // tangent by the untracked changes only (below TRACK k_n and TRACK_REL of each
        // element), less than the nonlinearity a Newton step leaves. Measured on the tension
        // test: 453 instead of 832 CG iterations, 2.96 s instead of 3.45 s, the same beams.
        // Once a relaxation has been slow more than once, the untracked changes are what
        // slows it (near a failure the smallest eigenvalue falls towards them): K is then
        // the exact tangent, and the factor that followed it only preconditions CG.
        solver->k_held = false;
        bool filled = false;
        if (solver->have_pattern && solver->have_factor &&
            solver->follow(TRACK * beam->mean_kn())) {
          if (nslow > 1 || exact)
            filled = solver->fill(nmobile, elems, nel, reg);
          else
            filled = solver->k_held =
                solver->fill(nmobile, solver->held, solver->held.size() / ELEM, reg);
        }
        if (!filled) {
          solver->k_held = false;
          solver->have_factor = false;
          if (!solver->have_pattern || !solver->fill(nmobile, elems, nel, reg)) {
            solver->build_pattern(nmobile, elems, nel);
            solver->fill(nmobile, elems, nel, reg);
          }
        }
      }
      // CG to the outer tolerance. Measured: stopping at 1e-2 of |rhs| (with a floor at a
      // tenth of tol) takes the tension test from 3.7 s to 2.9 s with the same beams, but
      // changed the coupled well test's equilibria (14 beams instead of 13 at tol 1e-8, and a
      // stall into garbage with another tracking threshold): near discs that lost their beams
      // the matrix is nearly singular, and an inexact step there picks a different path.
      const double stop = std::max(1e-12 * rhs.norm(), 0.1 * tol * fscale);
      const double t1 = platform::walltime();
      timing[T_ASSEMBLE] += t1 - t0;
      if (assemble) ntiming[T_ASSEMBLE]++;
      status = solver->solve(rhs, du, stop, refactor_iters, step_linear, step_factor);
      timing[T_SOLVE] += platform::walltime() - t1;
      if (status == 0 && !du.allFinite()) status = 2;
      Eigen::Map<Eigen::VectorXd>(duvec.data(), 3 * nmobile) = du;
    }
    MPI_Bcast(&status, 1, MPI_INT, 0, world);
    if (status == 1)
      error->all(FLERR, Error::NOLASTLINE,
                 "Fix hfrac/relax: factorisation of the stiffness failed");
    if (status == 2)
      error->all(FLERR, Error::NOLASTLINE, "Fix hfrac/relax: Newton step is not finite");
    MPI_Bcast(duvec.data(), 3 * nmobile, MPI_DOUBLE, 0, world);
    // a load that follows the geometry (fix hfrac/flow monolithic): the step of the coupled
    // tangent. Its forces change within the relaxation, so no step is judged by the potential
    const bool follow = load && load->follows();
    if (follow && coupled_step(duvec) && me == 0)
      du = Eigen::Map<Eigen::VectorXd>(duvec.data(), 3 * nmobile);

    // Apply the step, limited to a fifth of a bond length and 0.1 rad (a softened or
    // disconnected part can make the linear step huge), halved while the residual does not fall.
    // The residual, not the energy, judges the step: forces added by other fixes (an applied
    // load, fluid pressure) need not derive from an energy that this fix could evaluate.
    // A Newton step that finds no decrease in NHALF halvings is taken back, and damped steps
    // (Levenberg-Marquardt, mu growing tenfold from MU0) are tried instead; if none decreases
    // the residual, the relaxation stops there and says so.
    // A Newton step along which the potential rises (F . du <= 0: the tangent has negative
    // curvature along it, e.g. a disc pushed by a pressure force across the line of its last
    // beams) leads towards a saddle or a maximum and creeps there (measured: in.well on
    // packing seed 10, 300 iterations at residual 2.2, each step halved 5-11 times). Such a
    // step is kept only if it lowers the residual within NHALF_ASCENT halvings (an unstable
    // equilibrium close by, e.g. a sample under dead-load compression held at one disc, whose
    // rigid rotation has negative curvature); else damped steps with a positive definite
    // matrix, judged by the potential, are taken.
    double fdu = 0.0;
    if (me == 0) fdu = rhs.dot(du);
    MPI_Bcast(&fdu, 1, MPI_DOUBLE, 0, world);
    const double resid_in = resid;
    const bool creeping = ncreep >= NCREEP;
    std::vector<double> du_newton;
    if (creeping) du_newton = duvec;
    int accepted = creeping ? 0
                            : line_search(duvec, resid, fdu > 0.0 ? NHALF : NHALF_ASCENT, assemble,
                                          energy_mode && !follow);
    // A Newton step of a matrix assembled at an earlier state that finds no decrease: the
    // tangent is assembled here and the step tried again before any damping. Measured on the
    // compression test (examples/uniaxial, seed 5, tethered, step 45): after two steps that
    // each cut the residual 18-fold without an assembly, the stale matrix's step (length 11,
    // cut to a fifth of a bond) and every damped step of that matrix raised the residual, and
    // the relaxation stopped at 3.6e-5 > tol; assembled anew, one step took it to 7.6e-8.
    if (!accepted && !creeping && !assembled) {
      nstale++;
      assemble = 1;
      exact = true;
      continue;
    }
    if (creeping) ncreeping++;
    bool damped_step = false;
    // A Newton step of an indefinite factor (negative pivots: the tangent has negative
    // curvature) that found no decrease: first the step of the factor with its negative pivots
    // made positive (hfrac_ldlt.h solve_abs), a positive definite matrix, so a descent direction
    // of the potential, for one solve with the factor at hand, judged by the potential as the
    // damped steps are; each damped step costs a factorisation, and one more follows it.
    // Measured on the compression test (examples/uniaxial, tethered, seeds 1 and 4): 47 and 23
    // such steps took the place of 90 and 32 damped ones (4 and 3 left), 405 and 299
    // factorisations instead of 629 and 364, 10 % and 4 % less wall time, the same beams in the
    // same order (tau within 2.5e-6).
    if (!accepted && !creeping) {
      int ok = 0;
      if (me == 0 && solver->have_factor && solver->ldlt.negative_pivots() > 0) {
        du = solver->ldlt.solve_abs(rhs);
        ok = du.allFinite() ? 1 : 0;
        if (ok) Eigen::Map<Eigen::VectorXd>(duvec.data(), 3 * nmobile) = du;
      }
      MPI_Bcast(&ok, 1, MPI_INT, 0, world);
      if (ok) {
        MPI_Bcast(duvec.data(), 3 * nmobile, MPI_DOUBLE, 0, world);
        accepted = line_search(duvec, resid, NHALF, assemble, !follow);
        nflipped++;
        if (accepted) energy_mode = damped_step = true;
      }
    }
    for (double mu = MU0; !accepted && mu <= MU_MAX; mu *= 10.0) {
      int ok = 0;
      if (me == 0) {
        ok = solver->solve_damped(rhs, du, mu, REGULARISE * beam->mean_kn()) ? 1 : 0;
        if (ok) Eigen::Map<Eigen::VectorXd>(duvec.data(), 3 * nmobile) = du;
        step_factor++;
      }
      MPI_Bcast(&ok, 1, MPI_INT, 0, world);
      if (!ok) continue;
      MPI_Bcast(duvec.data(), 3 * nmobile, MPI_DOUBLE, 0, world);
      accepted = line_search(duvec, resid, NHALF_DAMPED, assemble, !follow);
      ndamped++;
      if (accepted) energy_mode = damped_step = true;
    }
    if (!accepted && creeping)    // no damped step found a decrease: the Newton step after all
      accepted = line_search(du_newton, resid, fdu > 0.0 ? NHALF : NHALF_ASCENT, assemble,
                             energy_mode && !follow);
    ncreep = (accepted && !damped_step && resid > CREEP * resid_in) ? ncreep + 1 : 0;
    if (!accepted) {
      stalled = true;
      break;
    }
    nslow += assemble;
  }
  last_residual = resid;
  // the counters live on rank 0; every rank reports them (compute_vector)
  int stats[2] = {step_linear, step_factor};
  MPI_Bcast(stats, 2, MPI_INT, 0, world);
  run_linear += stats[0] - linear0;
  run_factor += stats[1] - factor0;
  step_linear = stats[0];
  step_factor = stats[1];
  return it;
}

/* The Newton step with a load that follows the geometry (GeometryLoad): du0 = K^-1 F in, on
   every rank, and du0 + K^-1 df out, df the load's change along the coupled step; false, and
   du0 left as it is, where the load has none. */
bool FixHFRACRelax::coupled_step(std::vector<double> &duvec)
{
  const tagint ntag = (tagint) mobile_index.size() - 1;
  std::vector<double> a(2 * (ntag + 1), 0.0), df;
  for (tagint t = 0; t <= ntag; t++) {
    const int k = mobile_index[t];
    if (k < 0) continue;
    a[2 * t] = duvec[3 * k];
    a[2 * t + 1] = duvec[3 * k + 1];
  }
  if (!load->step_force(a, df)) return false;
  const std::vector<int> sym = mirror_tags(ntag + 1);
  int status = 0;
  if (comm->me == 0) {
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(3 * nmobile), dc(3 * nmobile);
    for (tagint t = 0; t <= ntag && 2 * t + 1 < (tagint) df.size(); t++) {
      const int k = mobile_index[t];
      if (k < 0) continue;
      rhs[3 * k] = df[2 * t];
      rhs[3 * k + 1] = df[2 * t + 1];
      if (!sym.empty() && sym[t]) rhs[3 * k + sym_dir] = 0.0;
    }
    const double t1 = platform::walltime();
    status = solver->solve(rhs, dc, 1e-10 * rhs.norm(), refactor_iters, step_linear, step_factor);
    timing[T_SOLVE] += platform::walltime() - t1;
    if (status == 0 && dc.allFinite())
      Eigen::Map<Eigen::VectorXd>(duvec.data(), 3 * nmobile) += dc;
    else
      status = 1;
  }
  MPI_Bcast(&status, 1, MPI_INT, 0, world);
  if (status) return false;
  MPI_Bcast(duvec.data(), 3 * nmobile, MPI_DOUBLE, 0, world);
  return true;
}

/* The step s du along du (Newton's layout: 3 per mobile disc), s from the step limit down by
   halving at most nhalf times, until the residual falls below resid. Returns 1 and leaves the
   discs there (resid the new residual, assemble set when the matrix should be assembled
   anew), or 0 with the discs back where they started. */
int FixHFRACRelax::line_search(const std::vector<double> &du, double &resid, int nhalf,
                               int &assemble, bool energy)
{
  double umax = 0.0, tmax = 0.0;
  for (int a = 0; a < nmobile; a++) {
    umax = std::max({umax, std::fabs(du[3 * a]), std::fabs(du[3 * a + 1])});
    tmax = std::max(tmax, std::fabs(du[3 * a + 2]));
  }
  double scale =
      std::min({1.0, 0.2 * lscale / std::max(umax, 1e-300), 0.1 / std::max(tmax, 1e-300)});
  double applied = 0.0;
  auto move_to = [&](double target) {
    const double s = target - applied;
    for (int i = 0; i < atom->nlocal; i++)
      if (mobile(i)) {
        const int a = mobile_index[atom->tag[i]];
        atom->x[i][0] += s * du[3 * a];
        atom->x[i][1] += s * du[3 * a + 1];
        rotate(i, s * du[3 * a + 2]);
      }
    applied = target;
  };
  // The merit is the sum of squares: with the exact tangent every Newton step is a descent
  // direction for it (d/ds |F|^2 = -2 |F|^2), which the largest component is not (measured:
  // with it as the merit, relaxations of in.well on packing seed 1 stalled at residual 3).
  // energy: the merit is the potential Pi = E (beams, contacts) - F_ext . x, with F_ext the
  // forces the other fixes add, constant during a relaxation (pressure, tractions); the step
  // must lower it by an Armijo fraction of s F . du, where a decrease below the rounding of
  // the potential's terms falls back to the sum of squares.
  const double merit0 = norm2;
  double e0 = 0.0, fdu = 0.0, wext = 0.0;
  if (energy) {
    double loc[3] = {e_int, 0.0, 0.0}, all[3];
    for (int i = 0; i < atom->nlocal; i++)
      if (mobile(i)) {
        const int a = mobile_index[atom->tag[i]];
        const double g[3] = {atom->f[i][0], atom->f[i][1], atom->torque[i][2]};
        for (int c = 0; c < 3; c++) {
          loc[1] += g[c] * du[3 * a + c];
          loc[2] += (g[c] - fint[3 * i + c]) * du[3 * a + c];
        }
      }
    MPI_Allreduce(loc, all, 3, MPI_DOUBLE, MPI_SUM, world);
    e0 = all[0];
    fdu = all[1];
    wext = all[2];
    if (!(fdu > 0.0)) return 0;    // not a descent direction of Pi
  }
  for (int tries = 0; tries <= nhalf; tries++) {
    move_to(scale);
    energy_force(0);
    const double r_new = residual();
    bool lower = norm2 < merit0;
    if (energy) {
      double e1;
      MPI_Allreduce(&e_int, &e1, 1, MPI_DOUBLE, MPI_SUM, world);
      // the potential judges the step only where the decrease it should bring, scale F . du,
      // lies above the rounding of the potential's terms. Judged while the internal energy
      // alone changed by more than its rounding, a step whose potential change was below it was
      // taken or refused by that rounding: measured on in.well at 10 times its rate without the
      // floor (unittest/test_flow.py), full Newton steps that took the residual from 3.2e-8 to
      // 4e-12 were refused, and the relaxation crept by 0.4 % per iteration to its maxiter
      const double noise = ENERGY_ROUND * (std::fabs(e0) + std::fabs(e1) + std::fabs(scale * wext));
      if (scale * fdu > noise) lower = (e1 - e0) - scale * wext <= -ARMIJO * scale * fdu;
    }
    if (lower) {
      assemble = (r_new > 0.1 * resid || tries > 0) ? 1 : 0;
      resid = r_new;
      return 1;
    }
    scale *= 0.5;
  }
  move_to(0.0);
  energy_force(0);
  residual();
  return 0;
}

/* ----------------------------------------------------------------------
   FIRE on (x, y, l theta) with unit masses; v and omega hold the velocities
------------------------------------------------------------------------- */

int FixHFRACRelax::relax_fire()
{
  static constexpr double FINC = 1.1, FDEC = 0.5, ALPHA0 = 0.1, FALPHA = 0.99;
  static constexpr int NMIN = 5;
  double **v = atom->v, **om = atom->omega;
  const double l = lscale;
  for (int i = 0; i < atom->nlocal; i++)
    if (mobile(i)) v[i][0] = v[i][1] = om[i][2] = 0.0;
  double dt = 0.1 * dtmax, alpha = ALPHA0;
  int npos = 0, it = 0;
  energy_force(0);
  double resid = residual();
  for (; it < maxiter && resid > tol; it++) {
    v = atom->v;
    om = atom->omega;
    double **f = atom->f, **t = atom->torque;
    double loc[3] = {0, 0, 0}, s[3];
    for (int i = 0; i < atom->nlocal; i++)
      if (mobile(i)) {
        const double ft = t[i][2] / l, vt = om[i][2] * l;
        loc[0] += f[i][0] * v[i][0] + f[i][1] * v[i][1] + ft * vt;
        loc[1] += v[i][0] * v[i][0] + v[i][1] * v[i][1] + vt * vt;
        loc[2] += f[i][0] * f[i][0] + f[i][1] * f[i][1] + ft * ft;
      }
    MPI_Allreduce(loc, s, 3, MPI_DOUBLE, MPI_SUM, world);
    const double power = s[0], vnorm = std::sqrt(s[1]), fnorm = std::sqrt(s[2]);
    if (power > 0.0) {
      const double mix = fnorm > 0.0 ? alpha * vnorm / fnorm : 0.0;
      for (int i = 0; i < atom->nlocal; i++)
        if (mobile(i)) {
          v[i][0] = (1.0 - alpha) * v[i][0] + mix * f[i][0];
          v[i][1] = (1.0 - alpha) * v[i][1] + mix * f[i][1];
          om[i][2] = (1.0 - alpha) * om[i][2] + mix * t[i][2] / (l * l);
        }
      if (++npos > NMIN) {
        dt = std::min(dt * FINC, dtmax);
        alpha *= FALPHA;
      }
    } else {
      npos = 0;
      dt *= FDEC;
      alpha = ALPHA0;
      for (int i = 0; i < atom->nlocal; i++)
        if (mobile(i)) v[i][0] = v[i][1] = om[i][2] = 0.0;
    }
    // semi-implicit Euler step
    for (int i = 0; i < atom->nlocal; i++)
      if (mobile(i)) {
        v[i][0] += dt * f[i][0];
        v[i][1] += dt * f[i][1];
        om[i][2] += dt * t[i][2] / (l * l);
        atom->x[i][0] += dt * v[i][0];
        atom->x[i][1] += dt * v[i][1];
        rotate(i, dt * om[i][2]);
      }
    energy_force(0);
    resid = residual();
  }
  last_residual = resid;
  return it;
}

/* ----------------------------------------------------------------------
   Polak-Ribiere conjugate gradients with a secant line search on F.h,
   the search direction kept in v (x, y) and omega (theta)
------------------------------------------------------------------------- */

int FixHFRACRelax::relax_cg()
{
  const double l = lscale;
  auto sum = [&](double loc) {
    double s;
    MPI_Allreduce(&loc, &s, 1, MPI_DOUBLE, MPI_SUM, world);
    return s;
  };
  auto fh = [&]() {    // generalized force . direction, with theta scaled by l
    double loc = 0.0;
    for (int i = 0; i < atom->nlocal; i++)
      if (mobile(i))
        loc += atom->f[i][0] * atom->v[i][0] + atom->f[i][1] * atom->v[i][1] +
            atom->torque[i][2] * atom->omega[i][2];
    return sum(loc);
  };
  auto ff = [&]() {
    double loc = 0.0;
    for (int i = 0; i < atom->nlocal; i++)
      if (mobile(i))
        loc += atom->f[i][0] * atom->f[i][0] + atom->f[i][1] * atom->f[i][1] +
            atom->torque[i][2] * atom->torque[i][2] / (l * l);
    return sum(loc);
  };
  auto move = [&](double a) {
    for (int i = 0; i < atom->nlocal; i++)
      if (mobile(i)) {
        atom->x[i][0] += a * atom->v[i][0];
        atom->x[i][1] += a * atom->v[i][1];
        rotate(i, a * atom->omega[i][2]);
      }
  };
  // previous forces for Polak-Ribiere, by atom ID (atoms may migrate between evaluations, and
  // fix enforce2d clears the z components of v and the x, y ones of omega)
  std::vector<double> fold(3 * (atom->map_tag_max + 1), 0.0);
  energy_force(0);
  double resid = residual();
  for (int i = 0; i < atom->nlocal; i++) {
    if (!mobile(i)) continue;
    atom->v[i][0] = atom->f[i][0];
    atom->v[i][1] = atom->f[i][1];
    atom->omega[i][2] = atom->torque[i][2] / (l * l);
  }
  double gg = ff();
  double alpha = 1e-2 / std::sqrt(beam->mean_kn());
  const int nrestart = 50;
  int it = 0;
  for (; it < maxiter && resid > tol; it++) {
    for (int i = 0; i < atom->nlocal; i++) {
      if (!mobile(i)) continue;
      double *o = &fold[3 * atom->tag[i]];
      o[0] = atom->f[i][0];
      o[1] = atom->f[i][1];
      o[2] = atom->torque[i][2];
    }
    const double d0 = -fh();    // directional derivative of the energy at 0
    if (d0 >= 0.0) {            // not a descent direction: restart along the force
      for (int i = 0; i < atom->nlocal; i++) {
        if (!mobile(i)) continue;
        atom->v[i][0] = atom->f[i][0];
        atom->v[i][1] = atom->f[i][1];
        atom->omega[i][2] = atom->torque[i][2] / (l * l);
      }
      continue;
    }
    move(alpha);
    energy_force(0);
    const double d1 = -fh();
    double astar = (d0 - d1) != 0.0 ? alpha * d0 / (d0 - d1) : alpha;
    if (!(astar > 0.0) || astar > 100.0 * alpha) astar = 2.0 * alpha;
    move(astar - alpha);
    energy_force(0);
    alpha = astar;
    resid = residual();
    // Polak-Ribiere
    double loc = 0.0;
    for (int i = 0; i < atom->nlocal; i++)
      if (mobile(i)) {
        const double *o = &fold[3 * atom->tag[i]];
        loc += atom->f[i][0] * (atom->f[i][0] - o[0]) + atom->f[i][1] * (atom->f[i][1] - o[1]) +
            atom->torque[i][2] * (atom->torque[i][2] - o[2]) / (l * l);
      }
    const double gg_new = ff();
    double beta = std::max(0.0, sum(loc) / gg);
    if ((it + 1) % nrestart == 0) beta = 0.0;
    gg = gg_new;
    for (int i = 0; i < atom->nlocal; i++) {
      if (!mobile(i)) continue;
      atom->v[i][0] = atom->f[i][0] + beta * atom->v[i][0];
      atom->v[i][1] = atom->f[i][1] + beta * atom->v[i][1];
      atom->omega[i][2] = atom->torque[i][2] / (l * l) + beta * atom->omega[i][2];
    }
  }
  last_residual = resid;
  return it;
}

/* ----------------------------------------------------------------------
   Loose pieces. A connected component of the beam graph that holds no disc outside the group
   (no held disc) is carried by contacts and loads alone: with frictionless contacts it has
   rigid-body modes and in general no equilibrium, so relaxations would stall on it or leave
   its position to round-off. Rule: such a piece is held where it is, from the relaxation in
   which it comes loose on (its discs leave the residual and the Newton system; contacts with
   it still act on the others, as with any held disc). Counted in output [8] and [9].
------------------------------------------------------------------------- */

inline bool FixHFRACRelax::mobile(int i) const
{
  return (atom->mask[i] & groupbit) && (tether > 0.0 || !loose[atom->tag[i]]);
}

/* loose tether K: each disc of a loose piece is tied to where it came loose by springs of
   stiffness K k_n (x, y) and K k_n l^2 (rotation), so that the piece keeps no rigid-body mode
   but moves under contacts and loads, with a reaction of K k_n times its displacement (held,
   the default, makes that reaction whatever the loads are: a crushed compression sample then
   stiffens against its held fragments). Adds the forces to the local loose discs and returns
   their energy on this rank. */
double FixHFRACRelax::tether_forces()
{
  const double k = tether * beam->mean_kn();
  double e = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    const tagint t = atom->tag[i];
    if (!loose[t] || !(atom->mask[i] & groupbit) || anchor[4 * t + 3] == 0.0) continue;
    e += spring_to(i, k, &anchor[4 * t]);
  }
  return e;
}

// disc i tied to at (x, y, theta) by k on x and y and k l^2 on the rotation: adds the force and
// torque, returns the energy
double FixHFRACRelax::spring_to(int i, double k, const double *at)
{
  const double kr = k * lscale * lscale;
  double d[3] = {atom->x[i][0] - at[0], atom->x[i][1] - at[1], 0.0};
  domain->minimum_image(d);
  const double dth = std::remainder(quat_angle_z(atom->quat[i]) - at[2], 2.0 * MY_PI);
  atom->f[i][0] -= k * d[0];
  atom->f[i][1] -= k * d[1];
  atom->torque[i][2] -= kr * dth;
  return 0.5 * (k * (d[0] * d[0] + d[1] * d[1]) + kr * dth * dth);
}

// the springs of other fixes on the local discs of the group; their energy on this rank
double FixHFRACRelax::spring_forces()
{
  const tagint ntag = spring.size() / 4 - 1;
  double e = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    const tagint t = atom->tag[i];
    if (t > ntag || spring[4 * t] == 0.0 || !(atom->mask[i] & groupbit)) continue;
    e += spring_to(i, spring[4 * t], &spring[4 * t + 1]);
  }
  return e;
}

/* The springs of other fixes, merged again when one of them changed them: the discs on springs
   anchor their pieces (find_loose), and the Newton matrix is assembled anew. */
void FixHFRACRelax::update_springs()
{
  std::vector<const HFRAC_NS::SpringSource *> src;
  std::vector<int> versions;
  for (auto *ifix : modify->get_fix_list())
    if (auto *s = dynamic_cast<HFRAC_NS::SpringSource *>(ifix)) {
      src.push_back(s);
      versions.push_back(s->springs_version());
    }
  if (versions == spring_versions) return;
  spring_versions = versions;
  spring.clear();
  for (auto *s : src) {
    const std::vector<double> &v = s->springs();
    if (v.size() > spring.size()) spring.resize(v.size(), 0.0);
    for (size_t t = 0; 4 * t + 3 < v.size(); t++) {
      const double k = v[4 * t], k0 = spring[4 * t];
      if (k == 0.0) continue;
      for (int c = 1; c < 4; c++)
        spring[4 * t + c] = (k0 * spring[4 * t + c] + k * v[4 * t + c]) / (k0 + k);
      spring[4 * t] = k0 + k;
    }
  }
  bool any = false;
  for (size_t t = 0; t < spring.size(); t += 4) any = any || spring[t] != 0.0;
  if (!any) spring.clear();
  if (graph_built) find_loose();
  spring_assemble = true;
}

// the beam graph and the held discs, gathered anew; every component without a held disc loose
void FixHFRACRelax::find_loose()
{
  std::vector<tagint> mine, held;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(atom->mask[i] & groupbit)) held.push_back(atom->tag[i]);
    for (int m = 0; m < atom->num_bond[i]; m++)
      if (atom->bond_type[i][m] > 0) {
        mine.push_back(atom->tag[i]);
        mine.push_back(atom->bond_atom[i][m]);
      }
  }
  const int nprocs = comm->nprocs;
  auto allgather = [&](const std::vector<tagint> &v) {
    int n = v.size();
    std::vector<int> counts(nprocs), displs(nprocs, 0);
    MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
    for (int p = 1; p < nprocs; p++) displs[p] = displs[p - 1] + counts[p - 1];
    std::vector<tagint> all(displs.back() + counts.back());
    MPI_Allgatherv(v.data(), n, MPI_LMP_TAGINT, all.data(), counts.data(), displs.data(),
                   MPI_LMP_TAGINT, world);
    return all;
  };
  const auto bonds = allgather(mine), held_all = allgather(held);
  const tagint ntag = atom->map_tag_max;
  beam_adj.assign(ntag + 1, {});
  for (size_t k = 0; k < bonds.size(); k += 2) {
    beam_adj[bonds[k]].push_back(bonds[k + 1]);
    beam_adj[bonds[k + 1]].push_back(bonds[k]);
  }
  for (auto &a : beam_adj) {    // with newton_bond off each bond is listed twice
    std::sort(a.begin(), a.end());
    a.erase(std::unique(a.begin(), a.end()), a.end());
  }
  held_tag.assign(ntag + 1, 0);
  for (tagint t : held_all) held_tag[t] = 1;
  // a disc on a spring of another fix anchors its piece as a held one does
  for (tagint t = 1; t <= ntag && 4 * t < (tagint) spring.size(); t++)
    if (spring[4 * t] != 0.0) held_tag[t] = 1;
  // every disc reached from a held one by beams is anchored
  std::vector<char> anchored(held_tag);
  std::vector<tagint> front;
  for (tagint t = 1; t <= ntag; t++)
    if (held_tag[t]) front.push_back(t);
  while (!front.empty()) {
    const tagint t = front.back();
    front.pop_back();
    for (tagint u : beam_adj[t])
      if (!anchored[u]) {
        anchored[u] = 1;
        front.push_back(u);
      }
  }
  bigint nl = 0;
  for (int i = 0; i < atom->nlocal; i++) nl += !anchored[atom->tag[i]];
  MPI_Allreduce(MPI_IN_PLACE, &nl, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  std::vector<char> now(ntag + 1, 0);
  for (tagint t = 1; t <= ntag; t++) now[t] = !anchored[t];
  // atoms that do not exist are marked loose too; harmless, they are never looked up
  const bool changed = graph_built && now != loose;
  loose.swap(now);
  if (changed || (tether > 0.0 && !graph_built)) loose_changed();
  nloose = nl;
  graph_built = true;
}

/* A beam lo-hi was removed: if lo and hi are no longer connected, one side has come off. Two
   searches from lo and from hi grow in turn until they meet (the usual case, a few discs
   away) or one runs out: that side is a piece of its own, loose if it holds no held disc. */
void FixHFRACRelax::graph_remove(tagint lo, tagint hi)
{
  if (!graph_built) return;
  for (auto [a, b] : {std::make_pair(lo, hi), std::make_pair(hi, lo)}) {
    auto &v = beam_adj[a];
    v.erase(std::remove(v.begin(), v.end(), b), v.end());
  }
  if (loose[lo] && loose[hi]) return;            // inside a piece that is loose already
  std::vector<char> seen(beam_adj.size(), 0);    // 1: reached from lo, 2: from hi
  std::vector<tagint> front[2] = {{lo}, {hi}}, piece[2] = {{lo}, {hi}};
  seen[lo] = 1;
  seen[hi] = 2;
  int done = -1;
  for (int side = 0; done < 0; side = 1 - side) {
    if (front[side].empty()) {
      done = side;
      break;
    }
    std::vector<tagint> next;
    for (tagint t : front[side])
      for (tagint u : beam_adj[t]) {
        if (seen[u] == side + 1) continue;
        if (seen[u]) return;    // met: still one piece
        seen[u] = side + 1;
        next.push_back(u);
        piece[side].push_back(u);
      }
    front[side].swap(next);
  }
  bool has_held = false;
  for (tagint t : piece[done]) has_held = has_held || held_tag[t];
  if (has_held) {
    find_loose();    // the other side may have lost its only held discs
    return;
  }
  for (tagint t : piece[done]) loose[t] = 1;
  bigint nl = 0;
  for (int i = 0; i < atom->nlocal; i++) nl += loose[atom->tag[i]];
  MPI_Allreduce(MPI_IN_PLACE, &nl, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  if (nl != nloose) {
    nloose = nl;
    loose_changed();
  }
}

// the mobile set changed: the Newton system is rebuilt over the new one; with loose tether the
// mobile set stays, and the new loose discs are tethered where they are now
void FixHFRACRelax::loose_changed()
{
  if (tether > 0.0) {
    const tagint ntag = loose.size() - 1;
    std::vector<double> mine(4 * (ntag + 1), 0.0);
    if ((tagint) anchor.size() != 4 * (ntag + 1)) anchor.assign(4 * (ntag + 1), 0.0);
    for (int i = 0; i < atom->nlocal; i++) {
      const tagint t = atom->tag[i];
      if (!loose[t] || anchor[4 * t + 3] != 0.0) continue;
      mine[4 * t] = atom->x[i][0];
      mine[4 * t + 1] = atom->x[i][1];
      mine[4 * t + 2] = quat_angle_z(atom->quat[i]);
      mine[4 * t + 3] = 1.0;
    }
    MPI_Allreduce(MPI_IN_PLACE, mine.data(), mine.size(), MPI_DOUBLE, MPI_SUM, world);
    for (tagint t = 0; t <= ntag; t++)
      if (mine[4 * t + 3] != 0.0)
        for (int c = 0; c < 4; c++) anchor[4 * t + c] = mine[4 * t + c];
    return;
  }
  if (method == NEWTON) build_mobile_index();
}

/* ----------------------------------------------------------------------
   breaking: the single beam with the largest tau > 1 over all ranks
   (ties: the lower tag pair), removed on every rank
------------------------------------------------------------------------- */

// the largest tau over all ranks, and its beam as lower tag x (max tag + 1) + higher tag (ties:
// the lowest); also kept in last_tau
double FixHFRACRelax::worst_beam(int64_t &kall)
{
  tagint *tag = atom->tag;
  int **bondlist = neighbor->bondlist;
  double taumax = -1.0;
  int64_t key = INT64_MAX;
  const int64_t base = (int64_t) atom->map_tag_max + 1;
  BeamResult res;
  int lo, hi;
  beam->prepare_rotations();
  for (int n = 0; n < neighbor->nbondlist; n++) {
    if (bondlist[n][2] <= 0) continue;
    const double tau = beam->evaluate(n, res, lo, hi);
    const int64_t k = (int64_t) tag[lo] * base + tag[hi];
    if (tau > taumax || (tau == taumax && k < key)) {
      taumax = tau;
      key = k;
    }
  }
  double tall;
  MPI_Allreduce(&taumax, &tall, 1, MPI_DOUBLE, MPI_MAX, world);
  if (taumax != tall) key = INT64_MAX;
  MPI_Allreduce(&key, &kall, 1, MPI_INT64_T, MPI_MIN, world);
  last_tau = tall;
  return tall;
}

bool FixHFRACRelax::break_worst()
{
  tagint *tag = atom->tag;
  int **bondlist = neighbor->bondlist;
  const int64_t base = (int64_t) atom->map_tag_max + 1;
  BeamResult res;
  int lo, hi;
  int64_t kall;
  const double tall = worst_beam(kall);
  if (!(tall > 1.0) || unbalanced) return false;
  const tagint tlo = kall / base, thi = kall % base;

  // what the log needs, from the one rank whose bond list holds the bond (with newton_bond off
  // two ranks hold it: take the one that owns the lower-tag atom)
  double info[5] = {0, 0, 0, 0, 0}, iall[5];
  for (int n = 0; n < neighbor->nbondlist; n++) {
    const int a = bondlist[n][0], b = bondlist[n][1];
    if (bondlist[n][2] <= 0) continue;
    if (!((tag[a] == tlo && tag[b] == thi) || (tag[a] == thi && tag[b] == tlo))) continue;
    beam->evaluate(n, res, lo, hi);
    if (!force->newton_bond && lo >= atom->nlocal) continue;    // the other copy has it
    info[0] = 0.5 * (atom->x[a][0] + atom->x[b][0]);
    info[1] = 0.5 * (atom->x[a][1] + atom->x[b][1]);
    info[2] = res.strain;
    info[3] = std::max(std::fabs(res.phi_i), std::fabs(res.phi_j));
    info[4] = 1.0;
    break;
  }
  MPI_Allreduce(info, iall, 5, MPI_DOUBLE, MPI_SUM, world);

  // take the beam's block, as the matrix and its factor hold it, out of both (rank 0)
  if (method == NEWTON && comm->me == 0 && solver->have_pattern) {
    const double t0 = platform::walltime();
    solver->remove(tlo, thi);
    timing[T_UPDATE] += platform::walltime() - t0;
    ntiming[T_UPDATE]++;
  }

  beam->remove_beam(tlo, thi);    // and tells the listeners (fix hfrac/flow)
  reneighbor_next = true;
  graph_remove(tlo, thi);
  nbroken++;
  step_breaks++;
  if (logfp) {
    fmt::print(logfp, "{} {} {} {:.10g} {:.8g} {:.8g} {:.8g} {:.8g} {}\n", update->ntimestep, tlo,
               thi, tall, iall[0], iall[1], iall[2], iall[3], nbroken);
    fflush(logfp);
  }
  return true;
}

/* ---------------------------------------------------------------------- */

void FixHFRACRelax::post_run()
{
  if (comm->me == 0)
    utils::logmesg(lmp,
                   "fix hfrac/relax: {} beams removed; wall time in {} force evaluations {:.3f} s, "
                   "{} assemblies {:.3f} s, linear solves {:.3f} s ({} CG iterations, {} "
                   "factorisations), {} beam-removal updates {:.3f} s\n",
                   nbroken, ntiming[T_FORCE], timing[T_FORCE], ntiming[T_ASSEMBLE],
                   timing[T_ASSEMBLE], timing[T_SOLVE], run_linear, run_factor, ntiming[T_UPDATE],
                   timing[T_UPDATE]);
  if (comm->me == 0 && (nloose || ndamped || nunbalanced || nstale || nflipped))
    utils::logmesg(lmp,
                   "fix hfrac/relax: {} discs in loose pieces ({} where they came loose), {} "
                   "steps of the factor with its negative pivots made positive, {} "
                   "damped Newton steps ({} times after creeping Newton steps), {} steps of an "
                   "earlier matrix retried with a new one, {} relaxations stopped above tol\n",
                   nloose,
                   tether > 0.0     ? "tethered"
                       : loose_free ? "held, without contacts,"
                                    : "held",
                   nflipped, ndamped, ncreeping, nstale, nunbalanced);
  if (comm->me == 0 && ntiming[T_REBREAK])
    utils::logmesg(lmp,
                   "fix hfrac/relax: {} removals with their relaxations took {:.4f} s ({:.4g} ms "
                   "each)\n",
                   ntiming[T_REBREAK], timing[T_REBREAK],
                   1e3 * timing[T_REBREAK] / ntiming[T_REBREAK]);
  for (int k = 0; k < NTIMING; k++) {
    timing[k] = 0.0;
    ntiming[k] = 0;
  }
  run_linear = run_factor = 0;
  ndamped = nunbalanced = ncreeping = nstale = nflipped = 0;
}

double FixHFRACRelax::compute_scalar()
{
  return (double) nbroken;
}

double FixHFRACRelax::compute_vector(int n)
{
  switch (n) {
    case 0:
      return step_breaks;
    case 1:
      return step_relax;
    case 2:
      return step_iter;
    case 3:
      return last_residual;
    case 4:
      return step_linear;
    case 5:
      return step_factor;
    case 6:
      return (double) nbroken;
    case 7:
      return step_lambda;
    case 8:
      return (double) nloose;
    case 9:
      return step_couple;
    case 10:
      return halted ? 1.0 : 0.0;
  }
  return 0.0;
}

void FixHFRACRelax::write_restart(FILE *fp)
{
  int n = 0;
  double list[1] = {(double) nbroken};
  n = 1;
  if (comm->me == 0) {
    int size = n * sizeof(double);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(list, sizeof(double), n, fp);
  }
}

void FixHFRACRelax::restart(char *buf)
{
  auto list = (double *) buf;
  nbroken = (bigint) list[0];
}
