/* ----------------------------------------------------------------------
   HFRAC: flow on the conjugate lattice (paper section 2.2, eqs. 8-12).

   Lattice. A pore per triangle of the bond network (read from a file, or found as the
   faces among the 3-cycles of the bonds), a throat across each bond edge. All geometry is
   taken from the reference (stress-free) positions: control volume = triangle area, the
   pore node is the circumcentre, so the node distance across an edge is along the edge
   normal and the two-point flux is exact for linear pressure on a Delaunay lattice
   (floored at 0.05 edge lengths for nearly cocircular pairs). Matrix conductance of a
   throat: lambda * w / l (w = bond length, l = node distance). A broken bond adds the
   cubic law (lambda / kmatrix) * b^3 / (12 l), b = max(d - d0, 0) + bres from the present
   positions of its two discs.

   Time stepping. Backward Euler on
     n A_i (p_i - p_i^0) / dt + (V_i - V_i^0) / dt = sum_j T_ij (p_j - p_i) + Q_i
   with V_i = fstore * (fracture volume b * l of the broken throats of pore i, halved between
   two pores) the optional fracture storage, evaluated at the geometry of the solve, so
   that injected - outflow = matrix storage + fracture storage holds to the solver residual.
   The system is scaled symmetrically to unit diagonal (contrasts of 1e10 and more between
   fracture and matrix throats otherwise stop the Krylov method at wrong matrix pressures)
   and solved by hypre (PCG or GMRES with BoomerAMG).

   Parallel layout. Each rank owns the pores whose lowest-tag disc it owns at the start of
   a run, numbered as one contiguous range of hypre rows. Shortcut (documented): the lattice
   geometry, the pressures and the apertures of broken throats are replicated on every rank
   (O(pores) memory and an allgather per solve); assembly and solve are distributed.

   Force. On each disc -grad(p) pi r^2 (eq. 10), the gradient a least-squares plane through
   the pressures of its pores (at their nodes) and of the boundary nodes on its edges,
   constant during a relaxation; discs left with no bond feel none.
------------------------------------------------------------------------- */

#include "fix_hfrac_flow.h"

#include "atom.h"
#include "bond_hfrac_beam.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "group.h"
#include "hfrac_lattice_geometry.h"
#include "hfrac_linear.h"
#include "hfrac_pore_lattice.h"
#include "hfrac_reference.h"
#include "math_const.h"
#include "memory.h"
#include "modify.h"
#include "region.h"
#include "update.h"

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <tuple>

using namespace LAMMPS_NS;
using namespace FixConst;
using namespace HFRAC_NS;
using MathConst::MY_PI;

#ifndef HFRAC_HAVE_HYPRE
bool HFRAC_NS::have_linear_solver()
{
  return false;
}
LinearSolver *HFRAC_NS::make_linear_solver(MPI_Comm, int, int, int, double, int)
{
  return nullptr;
}
#endif

static constexpr int NOFLOW = -1;
static constexpr int FIXED = -2;    // FIXED - k: fixed-pressure boundary k
static constexpr double LEN_FLOOR = 0.05;
static constexpr int NVECTOR = 26;
static constexpr int VERIFY_MAX = 4000;    // largest system the verify keyword solves densely
// refinements of one pressure solve, at most (measured: at most 9 on the isolated case of
// examples/flow at contrast 1e14; 0-18 in a whole in.well run on packing seeds 1-10)
static constexpr int MAX_REFINE = 50;

struct FixHFRACFlow::DirectFactor {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
};

// a node's secant compliance is updated only where its pressure moved by more than this
// fraction of the largest pressure (else the quotient is rounding)
static constexpr double SECANT_DP = 1e-9;
static constexpr int MAX_BACK = 4;    // backtracking halvings of a coupling trial in a row
// the damping of a stalled coupling sequence (relaxed): its range, and the fall of the merit
// that ends a damped phase
static constexpr double DAMP_MIN = 1e-2, DAMP_MAX = 1e6, DAMP_GAIN = 0.5;
// and the damped solves after which a phase ends if they did not lower the merit below DAMP_SLOW
// of its value before them
static constexpr int DAMP_TRY = 8;
static constexpr double DAMP_SLOW = 0.9;
// a suction beyond this fraction of the largest pressure is warned of (check_suction)
static constexpr double SUCTION_WARN = 0.1;

/* ---------------------------------------------------------------------- */

FixHFRACFlow::FixHFRACFlow(LAMMPS *_lmp, int narg, char **arg) :
    Fix(_lmp, narg, arg), built(false), npores(0), nnodes(0), nthroats(0), time(0.0),
    time_start(0.0), verify_err(0.0), verify_cond(0.0),
    have_vf(false), tot{0, 0, 0, 0}, tot_start{0, 0, 0, 0}, step_error(0.0), last_relres(0.0),
    last_iter(0), krylov_iter(0), nsetup(0), changed_since_setup(0), setup_iter(0), nsolve(0),
    step_open(false), dt_setup(0.0), time_assemble(0.0), time_gather(0.0), ilower(0), iupper(-1),
    nmax_atom(0), peratom(nullptr), refine_rounds(0), nretry(0), nrefine(0), nshort(0),
    worst_short(0.0)
{
  secant_ok = last_solve_relaxed = couple_done = false;
  step_couple = couple_most = 0;
  ncouple = 0;
  vg_end = geo_error = 0.0;
  lambda = 1.0;
  porosity = 0.1;
  kmatrix = 1e-6;
  bres = 1e-4;
  fstore = 0.0;
  p_init = 0.0;
  tol = 1e-10;
  maxiter = 500;
  method = LinearSolver::PCG;
  resolve = 0;
  reuse = 20;
  forceflag = 1;
  cellforce = 0;
  matrixflow = 1;
  nrows = 0;
  verify = 0;
  dump_every = 0;
  couple_tol = 1e-6;
  couple_max = 100;
  couple_newton = 1;
  newton_krylov = 0;
  newton_cut = 0;
  newton_fixed = 0;
  newton_floor = 0;
  last_dump = -1;
  cavitation = false;
  suction_warned = false;
  p_cav = 0.0;
  cav_rounds = 0;
  cav_kept = 0;
  cav_kept_void = 0.0;
  cav_touched = cav_most = 0;
  mirror_dir = -1;
  mirror_bit = 0;

  int iarg = 3;
  auto need = [&](const char *kw, int n) {
    if (iarg + n + 1 > narg)
      utils::missing_cmd_args(FLERR, fmt::format("fix hfrac/flow {}", kw), error);
  };
  // every number finite: inf and nan pass utils::numeric
  auto finite = [&](const char *kw, int k) {
    double v = utils::numeric(FLERR, arg[iarg + k], false, lmp);
    if (!std::isfinite(v)) error->all(FLERR, iarg + k, "Fix hfrac/flow {} must be finite", kw);
    return v;
  };
  auto positive = [&](const char *kw) {
    double v = finite(kw, 1);
    if (!(v > 0.0)) error->all(FLERR, iarg + 1, "Fix hfrac/flow {} must be > 0, not {}", kw, v);
    return v;
  };
  while (iarg < narg) {
    const char *kw = arg[iarg];
    if (strcmp(kw, "lambda") == 0) {
      need(kw, 1);
      lambda = positive(kw);
    } else if (strcmp(kw, "porosity") == 0) {
      need(kw, 1);
      porosity = positive(kw);
    } else if (strcmp(kw, "kmatrix") == 0) {
      need(kw, 1);
      kmatrix = positive(kw);
    } else if (strcmp(kw, "aperture") == 0) {
      need(kw, 1);
      bres = finite(kw, 1);
      if (bres < 0.0) error->all(FLERR, iarg + 1, "Fix hfrac/flow aperture must be >= 0");
    } else if (strcmp(kw, "fstore") == 0) {
      need(kw, 1);
      fstore = finite(kw, 1);
      if (fstore < 0.0) error->all(FLERR, iarg + 1, "Fix hfrac/flow fstore must be >= 0");
    } else if (strcmp(kw, "p0") == 0) {
      need(kw, 1);
      p_init = finite(kw, 1);
    } else if (strcmp(kw, "tol") == 0) {
      need(kw, 1);
      tol = positive(kw);
      if (tol >= 1.0) error->all(FLERR, iarg + 1, "Fix hfrac/flow tol must be < 1");
    } else if (strcmp(kw, "maxiter") == 0) {
      need(kw, 1);
      maxiter = utils::inumeric(FLERR, arg[iarg + 1], false, lmp);
      if (maxiter < 1) error->all(FLERR, iarg + 1, "Fix hfrac/flow maxiter must be >= 1");
    } else if (strcmp(kw, "solver") == 0) {
      need(kw, 1);
      if (strcmp(arg[iarg + 1], "pcg") == 0)
        method = LinearSolver::PCG;
      else if (strcmp(arg[iarg + 1], "gmres") == 0)
        method = LinearSolver::GMRES;
      else
        error->all(FLERR, iarg + 1, "Unknown fix hfrac/flow solver {}: use pcg or gmres",
                   arg[iarg + 1]);
    } else if (strcmp(kw, "resolve") == 0) {
      need(kw, 1);
      resolve = utils::logical(FLERR, arg[iarg + 1], false, lmp);
    } else if (strcmp(kw, "couple") == 0) {
      need(kw, 1);
      if (strcmp(arg[iarg + 1], "no") == 0) {
        couple_tol = 0.0;
      } else {
        need(kw, 2);
        couple_tol = positive(kw);
        if (couple_tol >= 1.0) error->all(FLERR, iarg + 1, "Fix hfrac/flow couple tol must be < 1");
        couple_max = utils::inumeric(FLERR, arg[iarg + 2], false, lmp);
        if (couple_max < 1)
          error->all(FLERR, iarg + 2, "Fix hfrac/flow couple maxiter must be >= 1");
        iarg++;
      }
    } else if (strcmp(kw, "mirror") == 0) {
      need(kw, 2);
      mirror_group = arg[iarg + 1];
      if (strcmp(arg[iarg + 2], "x") == 0)
        mirror_dir = 0;
      else if (strcmp(arg[iarg + 2], "y") == 0)
        mirror_dir = 1;
      else
        error->all(FLERR, iarg + 2, "Fix hfrac/flow mirror direction must be x or y, not {}",
                   arg[iarg + 2]);
      iarg++;
    } else if (strcmp(kw, "monolithic") == 0) {
      need(kw, 1);
      const std::string v = arg[iarg + 1];
      if (v == "no")
        monolithic = MONO_NO;
      else if (v == "rescue")
        monolithic = MONO_RESCUE;
      else if (v == "yes")
        monolithic = MONO_ALWAYS;
      else
        error->all(FLERR, iarg + 1, "Fix hfrac/flow monolithic must be no, rescue or yes, not {}",
                   v);
    } else if (strcmp(kw, "newton") == 0) {
      need(kw, 1);
      couple_newton = utils::logical(FLERR, arg[iarg + 1], false, lmp);
    } else if (strcmp(kw, "reuse") == 0) {
      need(kw, 1);
      reuse = utils::inumeric(FLERR, arg[iarg + 1], false, lmp);
      if (reuse < 0) error->all(FLERR, iarg + 1, "Fix hfrac/flow reuse must be >= 0");
    } else if (strcmp(kw, "force") == 0) {
      need(kw, 1);
      const std::string v = arg[iarg + 1];
      if (v != "cell" && v != "yes" && v != "no")
        error->all(FLERR, iarg + 1, "Fix hfrac/flow force must be yes, no or cell, not {}", v);
      cellforce = v == "cell";
      forceflag = v != "no";
    } else if (strcmp(kw, "loose") == 0) {
      need(kw, 1);
      if (strcmp(arg[iarg + 1], "open") == 0)
        loose_open = true;
      else if (strcmp(arg[iarg + 1], "wall") == 0)
        loose_open = false;
      else
        error->all(FLERR, iarg + 1, "Fix hfrac/flow loose must be wall or open, not {}",
                   arg[iarg + 1]);
    } else if (strcmp(kw, "matrix") == 0) {
      need(kw, 1);
      matrixflow = utils::logical(FLERR, arg[iarg + 1], false, lmp);
    } else if (strcmp(kw, "cavitation") == 0) {
      need(kw, 1);
      cavitation = strcmp(arg[iarg + 1], "no") != 0;
      if (cavitation) p_cav = finite(kw, 1);
    } else if (strcmp(kw, "verify") == 0) {
      need(kw, 1);
      verify = utils::logical(FLERR, arg[iarg + 1], false, lmp);
    } else if (strcmp(kw, "pores") == 0) {
      need(kw, 1);
      pores_file = arg[iarg + 1];
      if (utils::trim(pores_file).empty())
        error->all(FLERR, iarg + 1, "Fix hfrac/flow pores needs a file name");
    } else if (strcmp(kw, "dump") == 0) {
      need(kw, 2);
      dump_every = utils::inumeric(FLERR, arg[iarg + 1], false, lmp);
      if (dump_every < 1) error->all(FLERR, iarg + 1, "Fix hfrac/flow dump interval must be >= 1");
      dump_prefix = arg[iarg + 2];
      iarg += 1;
    } else if (strcmp(kw, "boundary") == 0) {
      need(kw, 3);
      Boundary b;
      b.region = arg[iarg + 1];
      if (strcmp(arg[iarg + 2], "pressure") == 0)
        b.fixed = true;
      else if (strcmp(arg[iarg + 2], "rate") == 0)
        b.fixed = false;
      else
        error->all(FLERR, iarg + 2, "Fix hfrac/flow boundary needs pressure or rate, not {}",
                   arg[iarg + 2]);
      b.value = finite("boundary value", 3);
      b.node = -1;
      b.flow = 0.0;
      b.pressure = b.fixed ? b.value : p_init;
      b.store = 0.0;
      b.has_p0 = false;
      iarg += 2;
      // a rate boundary's own storage (the wellbore's fluid, (c_f / c_T) times its volume) and
      // its initial pressure (default p0)
      while (!b.fixed && iarg + 2 < narg &&
             (strcmp(arg[iarg + 2], "store") == 0 || strcmp(arg[iarg + 2], "start") == 0)) {
        const bool st = strcmp(arg[iarg + 2], "store") == 0;
        if (iarg + 3 >= narg)
          utils::missing_cmd_args(FLERR, fmt::format("fix hfrac/flow boundary {}", arg[iarg + 2]),
                                  error);
        if (st) {
          b.store = finite("boundary store", 3);
          if (b.store < 0.0)
            error->all(FLERR, iarg + 3, "Fix hfrac/flow boundary store must be >= 0");
        } else {
          b.pressure = finite("boundary start", 3);
          b.has_p0 = true;
        }
        iarg += 2;
      }
      bnds.push_back(b);
    } else if (strcmp(kw, "source") == 0) {
      need(kw, 3);
      Source s;
      s.x = finite("source x", 1);
      s.y = finite("source y", 2);
      s.rate = finite("source rate", 3);
      s.node = -1;
      sources.push_back(s);
      iarg += 2;
    } else
      error->all(FLERR, iarg, "Unknown fix hfrac/flow keyword {}", kw);
    iarg += 2;
  }
  for (auto &b : bnds)
    if (!b.fixed && !b.has_p0) b.pressure = p_init;

  vector_flag = 1;
  size_vector = NVECTOR + 2 * bnds.size();
  global_freq = 1;
  extvector = 0;
  peratom_flag = 1;
  size_peratom_cols = 5;
  peratom_freq = 1;
  restart_global = 1;
  nmax_atom = atom->nmax;
  memory->create(peratom, std::max(nmax_atom, 1), 5, "hfrac/flow:peratom");
  array_atom = peratom;

  // fail at once, not at the first run, when the build has no hypre
  if (!have_linear_solver()) error->all(FLERR, "Fix hfrac/flow requires HFRAC built with hypre");
}

FixHFRACFlow::~FixHFRACFlow()
{
  memory->destroy(peratom);
}

int FixHFRACFlow::setmask()
{
  return PRE_FORCE | POST_FORCE | END_OF_STEP;
}

/* ---------------------------------------------------------------------- */

void FixHFRACFlow::init()
{
  if (!dynamic_cast<BondHFRACBeam *>(force->bond))
    error->all(FLERR, "Fix hfrac/flow requires bond_style hfrac/beam");
  if (domain->dimension != 2) error->all(FLERR, "Fix hfrac/flow requires dimension 2");
  if (atom->tag_enable == 0 || !atom->map_style)
    error->all(FLERR, "Fix hfrac/flow requires atom IDs and an atom map");
  if (!atom->radius_flag) error->all(FLERR, "Fix hfrac/flow requires atom attribute radius");
  if (domain->triclinic) error->all(FLERR, "Fix hfrac/flow does not support triclinic boxes");
  for (auto &b : bnds)
    if (!domain->get_region_by_id(b.region))
      error->all(FLERR, "Fix hfrac/flow boundary region {} does not exist", b.region);
  if (update->dt <= 0.0) error->all(FLERR, "Fix hfrac/flow requires a positive timestep");
  for (auto &s : sources)
    if (s.x < domain->boxlo[0] || s.x > domain->boxhi[0] || s.y < domain->boxlo[1] ||
        s.y > domain->boxhi[1])
      error->all(FLERR, "Fix hfrac/flow source {} {} lies outside the simulation box", s.x, s.y);
  // two fixes applying pressure forces would count the fluid twice
  if (forceflag)
    for (auto &ifix : modify->get_fix_by_style("^hfrac/flow$"))
      if (ifix != this && dynamic_cast<FixHFRACFlow *>(ifix)->forceflag)
        error->all(FLERR,
                   "Fix hfrac/flow {} and {} both apply pressure forces; use force no on one", id,
                   ifix->id);

  if (!mirror_group.empty()) {
    const int g = group->find(mirror_group);
    if (g < 0) error->all(FLERR, "Fix hfrac/flow mirror group {} does not exist", mirror_group);
    mirror_bit = group->bitmask[g];
  }
  if (!built) build_lattice();
  update_broken_from_bonds();
  partition();
  if (nrows == 0)
    error->all(FLERR,
               "Fix hfrac/flow matrix no: no node is reachable by fluid (no source, rate "
               "boundary or broken throat)");
  time_assemble = time_gather = time_direct = 0.0;    // post_run reports each run
}

void FixHFRACFlow::setup(int vflag)
{
  // fracture volumes of the present state: the baseline of the fracture storage
  if (!have_vf) {
    have_vf = true;
    update_apertures();
    fracture_volumes();
    vf_acc = vf;
    vg_end = 0.0;
    for (double v : vf) vg_end += v;
    if (nsolve == 0) tot.fracture = vg_end;
  }
  if ((int) beta.size() != nnodes) beta.assign(nnodes, 0.0);
  dt_flow = update->dt;
  post_force(vflag);
}

/* The nodes of a closed broken throat (its discs closer than its bond's length: a cut that a
   confinement closed, a fracture that shut) take at least the throat's compliance as a crack
   of its own length, dV/dp = fstore pi len^2 / (2 E'), shared between its nodes as its volume
   is, with E' taken as the beams' mean k_n (the lattice's E' is about 1.3 times it,
   examples/uniaxial). A closed throat's volume does not follow the pressure until the
   pressure undoes the closure, so its secant is 0; with beta 0 there the solve put the
   injected volume into the pores' storage, a pressure hundreds of times the stress that
   closed the throat, and the relaxation under it failed (examples/crack, the calibrated beams
   at K_m 0.3: under 0.005 in step 1, a pressure force of 6.8 f_ref at the source, 660 times
   the confinement; under 0.02 in step 2, 7.2 f_ref one solve after 0.0009 f_ref, the cut shut
   again in between). In the fix's first step, until a secant is known, the open broken throats
   (a cut at rest: examples/crack's KGD) take it too, for the same reason: at K_m 0.1 the first solve's
   pressure drove the first relaxation to a beam end rotated by pi against its chord, where
   the beam's energy jumps, and it stalled there (examples/crack README). beta drops out of
   the converged answer. */
void FixHFRACFlow::compliance_floor()
{
  auto *bond = dynamic_cast<BondHFRACBeam *>(force->bond);
  if (couple_tol <= 0.0 || fstore == 0.0 || !bond || follow_solve) return;
  const double E = bond->mean_kn();
  std::vector<double> c(nnodes, 0.0);
  bool any = false;
  // the open ones too in the fix's first step (and its setup) while no secant is known: the
  // cracks cut before the run (the wells have nothing broken then, and keep their answers)
  const bool open_too = !secant_known && (first_step < 0 || update->ntimestep == first_step);
  for (int t = 0; t < nthroats; t++) {
    const bool closed = open_dir[2 * t] == 0.0 && open_dir[2 * t + 1] == 0.0;
    if (!broken[t] || !(closed || open_too)) continue;
    const Throat &th = throats[t];
    const double ct = fstore * MY_PI * th.len * th.len / (2.0 * E);
    any = true;
    if (th.b >= 0) {    // shared as the throat's volume is (fracture_volumes)
      c[th.a] += 0.5 * ct;
      c[th.b] += 0.5 * ct;
    } else
      c[th.a] += ct;
  }
  if (any)
    for (int n = 0; n < nnodes; n++) beta[n] = std::max(beta[n], c[n]);
}

// the (sub-)step that the next solves integrate starts from the present state
void FixHFRACFlow::start_here()
{
  p_start = p;
  vf_start = vf_acc;
  tot_start = tot;
  lag_start = lag;
  time_start = time;
}

void FixHFRACFlow::pre_force(int)
{
  if (first_step < 0) first_step = update->ntimestep;
  // a new time step starts from the state the last one ended in
  start_here();
  tot_step = tot;
  p_step = p;
  vf_step = vf_acc;
  lag_step = lag;
  dt_flow = dt_cut = update->dt;
  t_end = time + dt_flow;
  step_cuts = 0;
  step_open = true;
  step_couple = 0;
  last_solve_relaxed = couple_done = false;
  following = monolithic == MONO_ALWAYS && forceflag;
  rescued = false;
  if (following) nfollow_steps++;
  // No Newton prediction of the coupled step here. One was tried (before the first relaxation
  // of a run, while no secant compliance is known), but its linear response needs a stiffness
  // that a run's setup does not assemble, so it silently did nothing; made to run, it took 559
  // coupling solves instead of 454 on examples/crack's kgd reference, with the same breaks
  // and pressures to 1e-7, and it cannot see a cut closed by a confinement (no open throat).
  solve();
}

/* ----------------------------------------------------------------------
   the lattice (every rank builds the same one)
------------------------------------------------------------------------- */

static RefGeom geom;    // reference positions by tag, valid while a lattice is built

void FixHFRACFlow::build_lattice()
{
  std::vector<char> present;
  geom = gather_reference(lmp, present);
  const bool from_restart = !pore_atoms.empty();

  auto area2 = [&](tagint a, tagint b, tagint c) {
    double bx, by, cx, cy;
    geom.delta(a, b, bx, by);
    geom.delta(a, c, cx, cy);
    return bx * cy - by * cx;
  };

  if (!pore_atoms.empty()) {
    // from a restart file
  } else if (!pores_file.empty()) {
    pore_atoms = read_pores_file(lmp, pores_file, "Fix hfrac/flow", present);
    check_pores_against_bonds();
  } else {
    // faces among the 3-cycles of the bond graph: on each side of each edge, the smallest
    // triangle (a 3-cycle that encloses other discs is never the smallest on any side)
    auto bonds = gather_bonds(lmp);
    const tagint ntag = present.size() - 1;
    std::vector<int> ptr(ntag + 2, 0);
    std::vector<tagint> adj;
    for (auto &b : bonds) ptr[b.first + 1]++;
    for (tagint t = 0; t <= ntag; t++) ptr[t + 1] += ptr[t];
    adj.resize(bonds.size());
    {
      std::vector<int> fill(ptr.begin(), ptr.end() - 1);
      for (auto &b : bonds) adj[fill[b.first]++] = b.second;
    }
    auto bonded = [&](tagint a, tagint b) {
      return std::binary_search(adj.begin() + ptr[a], adj.begin() + ptr[a + 1], b);
    };
    std::vector<std::array<tagint, 3>> cand;
    for (tagint a = 1; a <= ntag; a++)
      for (int m = ptr[a]; m < ptr[a + 1]; m++)
        for (int q = m + 1; q < ptr[a + 1]; q++)
          if (bonded(adj[m], adj[q])) cand.push_back({a, adj[m], adj[q]});
    struct Side {
      tagint u, v;
      int side;
      double area;
      int tri;
    };
    std::vector<Side> sides;
    for (int k = 0; k < (int) cand.size(); k++) {
      auto &t = cand[k];
      const double A = std::fabs(area2(t[0], t[1], t[2]));
      const int e[3][3] = {{0, 1, 2}, {0, 2, 1}, {1, 2, 0}};
      for (auto &ed : e) {
        const double s = area2(t[ed[0]], t[ed[1]], t[ed[2]]);
        sides.push_back({t[ed[0]], t[ed[1]], s > 0 ? 1 : -1, A, k});
      }
    }
    std::sort(sides.begin(), sides.end(), [](const Side &a, const Side &b) {
      return std::tie(a.u, a.v, a.side, a.area, a.tri) < std::tie(b.u, b.v, b.side, b.area, b.tri);
    });
    std::vector<int> wins(cand.size(), 0);
    for (size_t k = 0; k < sides.size(); k++)
      if (k == 0 || sides[k].u != sides[k - 1].u || sides[k].v != sides[k - 1].v ||
          sides[k].side != sides[k - 1].side)
        wins[sides[k].tri]++;
    for (int k = 0; k < (int) cand.size(); k++)
      if (wins[k] == 3) pore_atoms.push_back(cand[k]);
  }

  npores = pore_atoms.size();
  if (npores == 0) error->all(FLERR, "Fix hfrac/flow found no pores (bond triangles)");

  pore_area.resize(npores);
  pore_cx.resize(npores);
  pore_cy.resize(npores);
  for (int k = 0; k < npores; k++) {
    auto &t = pore_atoms[k];
    double A2 = area2(t[0], t[1], t[2]);
    if (A2 < 0.0) {
      std::swap(t[1], t[2]);    // counter-clockwise
      A2 = -A2;
    }
    if (A2 <= 0.0) error->all(FLERR, "Fix hfrac/flow pore {} {} {} has no area", t[0], t[1], t[2]);
    pore_area[k] = 0.5 * A2;
    // the node sits at the circumcentre, where the two-point fluxes are consistent
    double bx, by, cx, cy;
    geom.delta(t[0], t[1], bx, by);
    geom.delta(t[0], t[2], cx, cy);
    double ox, oy;
    circumcentre(bx, by, cx, cy, ox, oy);
    pore_cx[k] = geom.x[t[0]] + ox;
    pore_cy[k] = geom.y[t[0]] + oy;
  }

  make_throats();
  gradient_samples();
  node_tag_ptr.clear();    // post_force makes it anew

  storage0.assign(nnodes, 0.0);
  for (int k = 0; k < npores; k++) storage0[k] = porosity * pore_area[k];
  for (auto &b : bnds)
    if (!b.fixed) storage0[b.node] = b.store;
  pin.assign(nnodes, 0.0);
  lag.assign(nnodes, 0.0);
  lag_start = lag;
  if (from_restart && (int) p.size() != nnodes)
    error->all(FLERR,
               "Fix hfrac/flow: the restart file has {} flow nodes, the lattice with these "
               "boundaries {}",
               p.size(), nnodes);
  if ((int) p.size() != nnodes) {
    p.assign(nnodes, p_init);
    for (auto &b : bnds)
      if (!b.fixed && b.has_p0) p[b.node] = b.pressure;
  }
  p_start = p;
  vf.assign(nnodes, 0.0);
  vf_start = vf;
  for (auto &s : sources) {
    double best = INFINITY;
    for (int k = 0; k < npores; k++) {
      double dx = pore_cx[k] - s.x, dy = pore_cy[k] - s.y;
      if (geom.lx > 0.0) dx -= geom.lx * std::round(dx / geom.lx);
      if (geom.ly > 0.0) dy -= geom.ly * std::round(dy / geom.ly);
      if (dx * dx + dy * dy < best) {
        best = dx * dx + dy * dy;
        s.node = k;
      }
    }
    if (s.node < 0) error->all(FLERR, "Fix hfrac/flow source {} {} finds no pore", s.x, s.y);
  }
  built = true;
  geom = RefGeom();

  if (comm->me == 0) {
    int nb = 0;
    for (auto &th : throats) nb += (th.b != NOFLOW && th.b < 0) || th.b >= npores;
    utils::logmesg(lmp,
                   "fix hfrac/flow: {} pores, {} throats ({} on the outer boundary, {} joined to "
                   "boundary nodes), {} source(s)\n",
                   npores, nthroats,
                   std::count_if(throats.begin(), throats.end(),
                                 [](const Throat &t) {
                                   return t.b < 0;
                                 }),
                   nb, sources.size());
  }
}

/* A pores file must tile the bond network: no triangle twice; an edge borders at most two
   triangles, and two only from opposite sides (no overlap); every bond borders a triangle;
   every triangle has a bond among its edges, and an edge that is not a bond (one broken
   before the run, e.g. a pre-cut crack) is no longer than the longest bond. Otherwise the
   lattice has holes or overlaps that the mass balance cannot see (a triangle dropped next to
   the well, one of unbonded discs across a hole, ...). Uses geom (reference positions). */

void FixHFRACFlow::check_pores_against_bonds()
{
  const auto bonds = gather_bonds(lmp);
  double longest = 0.0;
  for (auto &b : bonds) {
    double dx, dy;
    geom.delta(b.first, b.second, dx, dy);
    longest = std::max(longest, std::sqrt(dx * dx + dy * dy));
  }
  auto is_bond = [&](tagint a, tagint b) {
    return std::binary_search(bonds.begin(), bonds.end(),
                              std::make_pair(std::min(a, b), std::max(a, b)));
  };
  auto name = [&](const std::array<tagint, 3> &t) {
    return fmt::format("{} {} {}", t[0], t[1], t[2]);
  };
  struct Side {
    tagint u, v;
    int side, tri;
  };
  std::vector<Side> sides;
  for (int k = 0; k < (int) pore_atoms.size(); k++) {
    const auto &t = pore_atoms[k];
    int nbond = 0;
    for (int e = 0; e < 3; e++) {
      const tagint u = std::min(t[e], t[(e + 1) % 3]), v = std::max(t[e], t[(e + 1) % 3]);
      const tagint w = t[(e + 2) % 3];
      double ex, ey, wx, wy;
      geom.delta(u, v, ex, ey);
      geom.delta(u, w, wx, wy);
      if (is_bond(u, v))
        nbond++;
      else if (std::sqrt(ex * ex + ey * ey) > 1.5 * longest)
        error->all(FLERR,
                   "Fix hfrac/flow pores file {}: edge {}-{} of triangle {} is no bond and "
                   "longer than 1.5 x the longest bond",
                   pores_file, u, v, name(t));
      sides.push_back({u, v, ex * wy - ey * wx > 0.0 ? 1 : -1, k});
    }
    if (nbond == 0)
      error->all(FLERR, "Fix hfrac/flow pores file {}: triangle {} has no bond among its edges",
                 pores_file, name(t));
  }
  std::sort(sides.begin(), sides.end(), [](const Side &a, const Side &b) {
    return std::tie(a.u, a.v, a.side, a.tri) < std::tie(b.u, b.v, b.side, b.tri);
  });
  for (size_t k = 1; k < sides.size(); k++)
    if (sides[k].u == sides[k - 1].u && sides[k].v == sides[k - 1].v &&
        sides[k].side == sides[k - 1].side) {
      const auto &a = pore_atoms[sides[k - 1].tri], &b = pore_atoms[sides[k].tri];
      if (a == b)
        error->all(FLERR, "Fix hfrac/flow pores file {}: triangle {} is listed twice", pores_file,
                   name(a));
      error->all(FLERR, "Fix hfrac/flow pores file {}: triangles {} and {} overlap at edge {}-{}",
                 pores_file, name(a), name(b), sides[k].u, sides[k].v);
    }
  for (auto &b : bonds) {
    const Side key{b.first, b.second, -2, -1};
    auto it = std::lower_bound(sides.begin(), sides.end(), key, [](const Side &x, const Side &y) {
      return std::tie(x.u, x.v, x.side) < std::tie(y.u, y.v, y.side);
    });
    if (it == sides.end() || it->u != b.first || it->v != b.second)
      error->all(FLERR, "Fix hfrac/flow pores file {}: bond {}-{} borders no triangle", pores_file,
                 b.first, b.second);
  }
}

void FixHFRACFlow::make_throats()
{
  struct Edge {
    tagint u, v;
    int pore;
  };
  std::vector<Edge> edges;
  edges.reserve(3 * npores);
  for (int k = 0; k < npores; k++) {
    auto &t = pore_atoms[k];
    for (int e = 0; e < 3; e++) {
      const tagint u = t[e], v = t[(e + 1) % 3];
      edges.push_back({std::min(u, v), std::max(u, v), k});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const Edge &a, const Edge &b) {
    return std::tie(a.u, a.v, a.pore) < std::tie(b.u, b.v, b.pore);
  });

  // signed distance from the circumcentre of pore k to the line of its edge (u, v), positive
  // towards the pore (hfrac_lattice_geometry.h)
  auto circ_distance = [&](int k, tagint u, tagint v) {
    auto &t = pore_atoms[k];
    double px[3], py[3];
    for (int m = 0; m < 3; m++) geom.delta(t[0], t[m], px[m], py[m]);
    int iu = 0, iv = 0;
    for (int m = 0; m < 3; m++) {
      if (t[m] == u) iu = m;
      if (t[m] == v) iv = m;
    }
    return node_edge_distance(px, py, iu, iv);
  };

  std::vector<Region *> regions;
  for (auto &b : bnds) {
    regions.push_back(domain->get_region_by_id(b.region));
    regions.back()->prematch();
  }
  nnodes = npores;
  for (auto &b : bnds)
    if (!b.fixed) b.node = nnodes++;
  std::vector<int> bnd_edges(bnds.size(), 0);
  struct Outer {
    tagint u, v;
    int r;         // the boundary it belongs to, or -1: closed
    int throat;    // its throat
    double mx;     // x of its midpoint
  };
  std::vector<Outer> outer;    // the edges that border one pore

  throats.clear();
  for (size_t k = 0; k < edges.size();) {
    size_t m = k + 1;
    while (m < edges.size() && edges[m].u == edges[k].u && edges[m].v == edges[k].v) m++;
    if (m - k > 2)
      error->all(FLERR, "Fix hfrac/flow: bond {}-{} borders {} pores; the lattice is not planar",
                 edges[k].u, edges[k].v, m - k);
    Throat th;
    th.ti = edges[k].u;
    th.tj = edges[k].v;
    double ex, ey;
    geom.delta(th.ti, th.tj, ex, ey);
    th.width = std::sqrt(ex * ex + ey * ey);
    th.a = edges[k].pore;
    th.mx = geom.x[th.ti] + 0.5 * ex;
    th.my = geom.y[th.ti] + 0.5 * ey;
    double h = circ_distance(th.a, th.ti, th.tj);
    if (m - k == 2) {
      th.b = edges[k + 1].pore;
      h += circ_distance(th.b, th.ti, th.tj);
    } else {
      th.b = NOFLOW;
      const double mx = geom.x[th.ti] + 0.5 * ex, my = geom.y[th.ti] + 0.5 * ey;
      outer.push_back({th.ti, th.tj, -1, (int) throats.size(), mx});
      for (size_t r = 0; r < bnds.size(); r++)
        if (regions[r]->match(mx, my, 0.0)) {
          th.b = bnds[r].fixed ? FIXED - (int) r : bnds[r].node;
          bnd_edges[r]++;
          outer.back().r = r;
          break;
        }
    }
    th.dual = h;
    th.len = std::max(h, LEN_FLOOR * th.width);
    th.tm = lambda * th.width / th.len;
    throats.push_back(th);
    k = m;
  }
  nthroats = throats.size();
  for (size_t r = 0; r < bnds.size(); r++)
    if (bnd_edges[r] == 0)
      error->all(FLERR,
                 "Fix hfrac/flow boundary region {} contains no boundary edge of the lattice",
                 bnds[r].region);

  // A rate boundary is a wellbore: it takes every hole of the lattice (a loop of boundary edges
  // other than the outer one) that its region reaches, whole. A hole's loop can reach beyond
  // the drilled circle where triangles are missing next to it: in.well's region of radius 3
  // once left one of the 17 wall edges of its hole closed on packing seed 3, and 6 and 11 of 25
  // and 30 on seeds 7 and 10 with radius 4. The outer loop (the one with the rightmost edge) is
  // left as the region selects it (an inflow on part of the outer boundary).
  {
    std::map<tagint, std::vector<int>> at;    // boundary edges at each disc
    for (size_t e = 0; e < outer.size(); e++) {
      at[outer[e].u].push_back(e);
      at[outer[e].v].push_back(e);
    }
    std::vector<int> loop(outer.size(), -1);
    int nloop = 0;
    for (size_t e0 = 0; e0 < outer.size(); e0++) {
      if (loop[e0] >= 0) continue;
      std::vector<int> stack = {(int) e0};
      loop[e0] = nloop;
      while (!stack.empty()) {
        const int e = stack.back();
        stack.pop_back();
        for (tagint t : {outer[e].u, outer[e].v})
          for (int e2 : at[t])
            if (loop[e2] < 0) {
              loop[e2] = nloop;
              stack.push_back(e2);
            }
      }
      nloop++;
    }
    int outermost = -1;
    double xmax = -INFINITY;
    for (size_t e = 0; e < outer.size(); e++)
      if (outer[e].mx > xmax) {
        xmax = outer[e].mx;
        outermost = loop[e];
      }
    for (size_t r = 0; r < bnds.size(); r++) {
      if (bnds[r].fixed) continue;
      std::vector<char> reached(nloop, 0);
      for (size_t e = 0; e < outer.size(); e++)
        if (outer[e].r == (int) r && loop[e] != outermost) reached[loop[e]] = 1;
      int added = 0;
      for (size_t e = 0; e < outer.size(); e++)
        if (reached[loop[e]] && outer[e].r != (int) r) {
          if (outer[e].r >= 0) bnd_edges[outer[e].r]--;
          outer[e].r = r;
          throats[outer[e].throat].b = bnds[r].node;
          bnd_edges[r]++;
          added++;
        }
      if (added && comm->me == 0)
        utils::logmesg(lmp,
                       "fix hfrac/flow: boundary {} takes the whole of the holes its region "
                       "reaches: {} edges beyond the region added\n",
                       bnds[r].region, added);
    }
  }

  node_throat_ptr.assign(nnodes + 1, 0);
  for (auto &th : throats) {
    node_throat_ptr[th.a + 1]++;
    if (th.b >= 0) node_throat_ptr[th.b + 1]++;
  }
  for (int n = 0; n < nnodes; n++) node_throat_ptr[n + 1] += node_throat_ptr[n];
  node_throat.resize(node_throat_ptr[nnodes]);
  std::vector<int> fill(node_throat_ptr.begin(), node_throat_ptr.end() - 1);
  for (int t = 0; t < nthroats; t++) {
    node_throat[fill[throats[t].a]++] = t;
    if (throats[t].b >= 0) node_throat[fill[throats[t].b]++] = t;
  }
  broken.assign(nthroats, 0);
  broken_version++;
  aperture.assign(nthroats, 0.0);
}

// sort per-atom items by tag (stable) and return where each tag's run starts (ntag + 2 offsets)
template <class T> static std::vector<int> group_by_tag(std::vector<T> &all, tagint ntag)
{
  std::stable_sort(all.begin(), all.end(), [](const T &a, const T &b) {
    return a.tag < b.tag;
  });
  std::vector<int> ptr(ntag + 2, 0);
  for (auto &item : all) ptr[item.tag + 1]++;
  for (tagint t = 0; t <= ntag; t++) ptr[t + 1] += ptr[t];
  return ptr;
}

void FixHFRACFlow::gradient_samples()
{
  // sample points of each disc, relative to its reference position
  const tagint ntag = geom.x.size() - 1;
  struct S {
    tagint tag;
    int node;
    double dx, dy;
  };
  std::vector<S> all;
  for (int k = 0; k < npores; k++) {
    auto &t = pore_atoms[k];
    for (int m = 0; m < 3; m++) {
      double dx, dy;
      geom.delta(t[m], t[0], dx, dy);
      all.push_back({t[m], k, dx + pore_cx[k] - geom.x[t[0]], dy + pore_cy[k] - geom.y[t[0]]});
    }
  }
  for (auto &th : throats)
    if (th.b != NOFLOW && (th.b < 0 || th.b >= npores)) {
      double ex, ey;
      geom.delta(th.ti, th.tj, ex, ey);
      all.push_back({th.ti, th.b, 0.5 * ex, 0.5 * ey});
      all.push_back({th.tj, th.b, -0.5 * ex, -0.5 * ey});
    }
  // a disc on the mirror line of a half-domain scene sees its pores reflected too: its plane
  // is the full domain's (the pressures are symmetric), not one fitted from one side
  std::vector<char> on(ntag + 1, 0);
  if (mirror_bit) {
    for (int i = 0; i < atom->nlocal; i++)
      if (atom->mask[i] & mirror_bit) on[atom->tag[i]] = 1;
    MPI_Allreduce(MPI_IN_PLACE, on.data(), on.size(), MPI_CHAR, MPI_MAX, world);
    const size_t n0 = all.size();
    for (size_t k = 0; k < n0; k++)
      if (on[all[k].tag]) {
        S r = all[k];
        (mirror_dir == 0 ? r.dx : r.dy) *= -1.0;
        all.push_back(r);
      }
  }
  sample_ptr = group_by_tag(all, ntag);
  sample_node.resize(all.size());
  sample_w.assign(3 * all.size(), 0.0);
  for (tagint t = 1; t <= ntag; t++) {
    const int lo = sample_ptr[t], hi = sample_ptr[t + 1];
    if (hi == lo) continue;
    // least-squares plane through the disc's samples (hfrac_lattice_geometry.h)
    std::vector<std::array<double, 2>> d;
    std::vector<std::array<double, 3>> w;
    for (int k = lo; k < hi; k++) {
      d.push_back({all[k].dx, all[k].dy});
      sample_node[k] = all[k].node;
    }
    plane_fit_weights(d, w);
    for (int k = lo; k < hi; k++)
      for (int c = 0; c < 3; c++) sample_w[3 * k + c] = w[k - lo][c];
  }
  force_samples(on);
}

/* ----------------------------------------------------------------------
   the pressure force of each disc as weights on node values. Eq. 10: -grad p pi r^2 from the
   gradient samples (half of it on the mirror line of a half-domain scene: the half model
   carries half of what the full one puts on the line). force cell: -(closed integral of p n)
   over the disc's dual cell, the polygon of the nodes of its pores (the Voronoi cell on a
   Delaunay lattice) closed along the bonds of the lattice boundary: each throat's dual edge
   carries the mean pressure of its two nodes, pushing its two discs apart, and a boundary
   edge's halves carry the boundary's pressure (a closed edge: the pore's own). The forces of
   a dual edge are equal and opposite, so they add up to the boundary's alone, and a uniform
   pressure pushes no disc.
------------------------------------------------------------------------- */

void FixHFRACFlow::force_samples(const std::vector<char> &on_mirror)
{
  const tagint ntag = geom.x.size() - 1;
  struct W {
    tagint tag;
    int node;
    double wx, wy;
  };
  std::vector<W> all;
  if (!cellforce) {
    std::vector<double> rad(ntag + 1, 0.0);
    for (int i = 0; i < atom->nlocal; i++)
      if (atom->tag[i] <= ntag) rad[atom->tag[i]] = atom->radius[i];
    MPI_Allreduce(MPI_IN_PLACE, rad.data(), rad.size(), MPI_DOUBLE, MPI_MAX, world);
    for (tagint t = 1; t <= ntag; t++) {
      const double area = MY_PI * rad[t] * rad[t] * (on_mirror[t] ? 0.5 : 1.0);
      for (int k = sample_ptr[t]; k < sample_ptr[t + 1]; k++)
        all.push_back(
            {t, sample_node[k], -sample_w[3 * k + 1] * area, -sample_w[3 * k + 2] * area});
    }
  } else {
    int negative = 0;    // non-Delaunay pairs: a pressurised dual edge there pulls its discs
    for (auto &th : throats) negative += th.dual < 0.0;
    if (negative && comm->me == 0)
      utils::logmesg(lmp, "fix hfrac/flow: force cell: {} dual edges of negative length\n",
                     negative);
    for (auto &th : throats) {
      double ex, ey;
      geom.delta(th.ti, th.tj, ex, ey);
      ex /= th.width;
      ey /= th.width;
      const bool interior = th.b >= 0 && th.b < npores;
      const int nb = th.b == NOFLOW ? th.a : th.b;    // the pressure beyond the bond
      // the dual edge (half of it from the node to the bond on the boundary) at the mean
      // pressure of its two ends, on i outwards along the bond, on j the opposite
      for (int node : {th.a, nb}) {
        const double c = 0.5 * th.dual;
        all.push_back({th.ti, node, -c * ex, -c * ey});
        all.push_back({th.tj, node, c * ex, c * ey});
      }
      if (interior) continue;
      // the bond on the lattice boundary: each half at the pressure beyond, along the outward
      // normal (away from the pore's third disc)
      const auto &t = pore_atoms[th.a];
      tagint third = t[0];
      for (int m = 0; m < 3; m++)
        if (t[m] != th.ti && t[m] != th.tj) third = t[m];
      double qx, qy;
      geom.delta(th.ti, third, qx, qy);
      double nx = ey, ny = -ex;
      if (nx * qx + ny * qy > 0.0) nx = -nx, ny = -ny;
      const double h = 0.5 * th.width;
      for (tagint tag : {th.ti, th.tj}) all.push_back({tag, nb, -h * nx, -h * ny});
    }
  }
  force_ptr = group_by_tag(all, ntag);
  force_node.resize(all.size());
  force_w.resize(2 * all.size());
  for (size_t k = 0; k < all.size(); k++) {
    force_node[k] = all[k].node;
    force_w[2 * k] = all[k].wx;
    force_w[2 * k + 1] = all[k].wy;
  }
}

// the pressure force on the disc of tag t: from the node values v (nullptr: the present
// pressures and boundary values; else a change of the node values, fixed boundaries unchanged)
void FixHFRACFlow::disc_force(tagint t, const std::vector<double> *v, double *f) const
{
  f[0] = f[1] = 0.0;
  if (t + 1 >= (tagint) force_ptr.size()) return;
  for (int k = force_ptr[t]; k < force_ptr[t + 1]; k++) {
    const int n = force_node[k];
    const double val = v ? (n >= 0 ? (*v)[n] : 0.0) : node_value(n);
    f[0] += force_w[2 * k] * val;
    f[1] += force_w[2 * k + 1] * val;
  }
}

/* ----------------------------------------------------------------------
   rows of each rank: the pores of its discs, contiguous
------------------------------------------------------------------------- */

void FixHFRACFlow::partition()
{
  const tagint ntag = atom->map_tag_max;
  std::vector<int> own(ntag + 1, -1), owner(ntag + 1, -1);
  for (int i = 0; i < atom->nlocal; i++) own[atom->tag[i]] = comm->me;
  MPI_Allreduce(own.data(), owner.data(), ntag + 1, MPI_INT, MPI_MAX, world);
  std::vector<int> node_rank(nnodes, 0);
  for (int k = 0; k < npores; k++) {
    for (tagint a : pore_atoms[k])
      if (a > ntag || owner[a] < 0)
        error->all(FLERR, "Fix hfrac/flow: disc {} of pore {} no longer exists", a, k);
    node_rank[k] = owner[pore_atoms[k][0]];
  }
  // matrix no: only the nodes that fluid can reach are unknowns (the pores of broken throats,
  // the sources' pores, the wellbore nodes); every other pore keeps its pressure
  std::vector<char> active(nnodes, matrixflow ? 1 : 0);
  if (!matrixflow) {
    for (auto &src : sources) active[src.node] = 1;
    for (auto &bd : bnds)
      if (!bd.fixed) active[bd.node] = 1;
    for (int t = 0; t < nthroats; t++)
      if (broken[t]) {
        active[throats[t].a] = 1;
        if (throats[t].b >= 0) active[throats[t].b] = 1;
      }
  }
  std::vector<int> count(comm->nprocs, 0), start(comm->nprocs, 0);
  for (int n = 0; n < nnodes; n++)
    if (active[n]) count[node_rank[n]]++;
  for (int r = 1; r < comm->nprocs; r++) start[r] = start[r - 1] + count[r - 1];
  nrows = start.back() + count.back();
  row_of_node.assign(nnodes, -1);
  node_of_row.resize(nrows);
  std::vector<int> fill = start;
  for (int n = 0; n < nnodes; n++)
    if (active[n]) {
      row_of_node[n] = fill[node_rank[n]]++;
      node_of_row[row_of_node[n]] = n;
    }
  ilower = start[comm->me];
  iupper = ilower + count[comm->me] - 1;
  solver.reset(make_linear_solver(world, ilower, iupper, method, tol, maxiter));
  changed_since_setup = 1 << 30;    // a new solver needs a setup
}

// every node a broken throat reaches is in the system (always, with matrix yes)
bool FixHFRACFlow::all_active() const
{
  if (matrixflow) return true;
  for (int t = 0; t < nthroats; t++)
    if (broken[t] &&
        (row_of_node[throats[t].a] < 0 || (throats[t].b >= 0 && row_of_node[throats[t].b] < 0)))
      return false;
  return true;
}

void FixHFRACFlow::update_broken_from_bonds()
{
  auto bonds = gather_bonds(lmp);
  for (int t = 0; t < nthroats; t++) {
    const bool present = std::binary_search(bonds.begin(), bonds.end(),
                                            std::make_pair(throats[t].ti, throats[t].tj));
    if (broken[t] != !present) {
      changed_since_setup++;
      broken_version++;
    }
    broken[t] = !present;
  }
}

void FixHFRACFlow::beam_removed(tagint lo, tagint hi)
{
  if (!built) return;
  // throats are sorted by (ti, tj)
  Throat key;
  key.ti = lo;
  key.tj = hi;
  auto it =
      std::lower_bound(throats.begin(), throats.end(), key, [](const Throat &a, const Throat &b) {
        return std::tie(a.ti, a.tj) < std::tie(b.ti, b.tj);
      });
  if (it == throats.end() || it->ti != lo || it->tj != hi) return;    // a bond of no pore
  const int t = it - throats.begin();
  if (broken[t]) return;
  broken[t] = 1;
  changed_since_setup++;
  broken_version++;
  last_solve_relaxed = couple_done = false;
  if (!all_active()) partition();    // matrix no: the new throat's pores join the system
  if (resolve && step_open) solve();
}

/* ----------------------------------------------------------------------
   Coupling with fix hfrac/relax (couple tol maxiter). The staggered scheme (flow solved at
   the start of a step, the geometry relaxed under its forces, the new fracture volume seen by
   the next step) is unstable once a fracture's compliance exceeds its storage and conductance
   over a step: in.well on packing seed 1 with fstore 0.03 alternated its wellbore pressure
   with growing amplitude until a relaxation failed. Here, after every relaxation that reached
   its tolerance, the flow of the same step is solved again at the new geometry and the
   network relaxed again under the new forces, until neither the pressures nor the apertures
   change by more than tol of their largest values: the backward Euler step of the coupled
   system. The fracture volume in each solve is linearised about the pressures the geometry is
   in equilibrium with, V(p) = V + beta (p - p_used) (a fixed-stress split for the fracture
   storage), beta per node the secant dV/dp of the last two solves of the sequence: for a
   uniform error mode of compliance C the iteration contracts by (C - beta) / (S + beta), so
   it converges for any beta > (C - S) / 2, in one step for beta = C, and beta cancels from the
   converged answer. Between steps, breaks and load changes beta keeps its last value (0 at
   first; at the nodes of a closed broken throat at least its compliance: compliance_floor). The
   sequence ends with a relaxation under the last pressures.
   With newton yes (default) each iterate is then improved by a Newton step on the coupled
   system (newton_step), which takes the coupling between nodes that a diagonal beta misses.
   Measured on in.well, packing seeds 1-10 (dt 1, fstore 0.03, couple tol 1e-6): the plain
   fixed point (beta = 0) diverges (seed 3, step 15: change 4.2 after 50 solves); the secant
   beta alone runs seeds 1-9 with at most 9-47 solves per sequence; with Newton steps at most
   4-7 (24 on seed 7), the same broken beams; seed 10 stops at step 26 (see the doc).
------------------------------------------------------------------------- */

// step cutting: at most this many halvings of a step, and the rounding of its end
static constexpr int MAX_CUTS = 6;
static constexpr double SUBSTEP_EPS = 1e-9;

bool FixHFRACFlow::relaxed(int k)
{
  if (couple_tol <= 0.0 || !built || !step_open) return false;
  if (couple_done) {    // the relaxation under the converged pressures is done
    couple_done = false;
    return false;
  }
  const std::vector<double> p_prev = p, b_prev = aperture;
  if (k == 0) {
    seq_k0 = 0;
    // a sequence after a break in a cut step integrates the whole step again, in sub-steps
    // of the cut length (its fracture volume gets the step's time to fill, as without a cut)
    if (step_cuts > 0 && time_start > t_end - update->dt + SUBSTEP_EPS * update->dt) {
      p_start = p_step;
      vf_start = vf_step;
      lag_start = lag_step;
      tot_start = tot_step;
      time_start = t_end - update->dt;
      dt_flow = dt_cut;
    }
  }
  const int k_all = k;
  k -= seq_k0;    // the solves of the present sequence (of this sub-step; see the cut below)
  if (k == 0) {
    damp = 0.0;
    seq_swing.clear();
  }
  const double damp_used = damp;
  secant_ok = last_solve_relaxed;
  damping = true;
  solve();
  damping = false;
  secant_ok = false;
  last_solve_relaxed = true;
  step_couple++;
  ncouple++;
  if (damp_used > 0.0) ndamped++;
  couple_most = std::max(couple_most, k + 1);
  double pscale = 0.0, dp = 0.0, bscale = 0.0, db = 0.0;
  for (int n = 0; n < nnodes; n++) {
    pscale = std::max(pscale, std::fabs(p[n]));
    // the change of the pressures as the next iterate takes them (on the floor): a node held
    // at the floor is left below it by its pin's leak, about 1e-8 of the pressures, which the
    // damping's factor below would make look large; and in a closed, confined crack, whose
    // pressures are small, 1.4e-5 of them (examples/crack, the calibrated beams at K_m 0.3
    // under 0.01: taken for a change in undamped solves, it never fell below couple tol 1e-6
    // and the coupling of step 1 failed after its 6 cuts with the merit at rounding)
    const double pn = cavitation ? std::max(p[n], p_cav) : p[n];
    dp = std::max(dp, std::fabs(pn - p_prev[n]));
  }
  pscale = std::max(pscale, fixed_pressure_max());
  int t_swing = -1;
  for (int t = 0; t < nthroats; t++)
    if (broken[t]) {
      bscale = std::max(bscale, aperture[t]);
      if (b_prev[t] > 0.0 && std::fabs(aperture[t] - b_prev[t]) > db) {
        db = std::fabs(aperture[t] - b_prev[t]);
        t_swing = t;
      }
    }
  if (t_swing >= 0) {
    auto it = seq_swing.find(t_swing);
    if (it == seq_swing.end()) it = seq_swing.insert({t_swing, {0.0, INFINITY, 0.0}}).first;
    auto &sw = it->second;
    sw[0] += 1.0;
    sw[1] = std::min({sw[1], b_prev[t_swing], aperture[t_swing]});
    sw[2] = std::max({sw[2], b_prev[t_swing], aperture[t_swing]});
  }
  dp /= std::max(pscale, 1e-300);
  db /= std::max(bscale, 1e-300);
  const double couple_change = std::max(dp, db);
  if (!std::isfinite(couple_change))
    error->all(FLERR,
               "Fix hfrac/flow: the coupling with the relaxation gave a non-finite change "
               "at step {}",
               update->ntimestep);
  if (couple_change <= couple_tol && damp_used == 0.0) {
    if (t_end - time > SUBSTEP_EPS * update->dt) {
      // a sub-step of a cut step converged: the next starts from its end, at most as long
      start_here();
      dt_flow = std::min(dt_flow, t_end - time_start);
      seq_k0 = k_all + 1;
      return true;    // relax under these pressures, then the next sub-step's first solve
    }
    couple_done = true;
    check_suction();
    return dp > 0.0;    // relax once more under the last pressures (unless they are unchanged)
  }
  if (k + 1 >= couple_max && monolithic == MONO_RESCUE && !rescued && forceflag) {
    // monolithic rescue: the rest of the step relaxes with the pressures following the
    // geometry (solve_following), from the state this sequence reached (once per step)
    following = rescued = true;
    nfollow_steps++;
    damp = 0.0;
    damp_phase = acc_valid = false;
    nback = 0;
    seq_k0 = k_all + 1;
    return true;
  }
  if (k + 1 >= couple_max) {
    // Step cutting: a sequence that has not converged in maxiter solves starts again from the
    // pressures it entered with, over half its time (the rest of the step follows in further
    // sub-steps of that length), at most MAX_CUTS times per step. See doc: Coupling.
    if (step_cuts >= MAX_CUTS) couple_error(k, dp, db);
    step_cuts++;
    ncuts++;
    dt_flow *= 0.5;
    dt_cut = dt_flow;
    p = seq_x0;
    damp = 0.0;
    damp_phase = acc_valid = false;
    nback = 0;
    seq_k0 = k_all + 1;
    return true;
  }
  const double merit = entry_merit;
  if (k == 0) {
    acc_valid = damp_phase = false;
    nback = 0;
    seq_x0 = p_prev;
  }
  // Damping of a stalled sequence (pseudo-transient continuation), in the second half of
  // maxiter only (the sequence then starts again from the pressures it entered with). Where
  // the Newton steps do not lower the merit (the backtracking spent), each further solve gets
  // an extra storage damp x the node's throat conductances x dt, centred on the pressures it
  // starts from (folded into beta by solve; it drops out of a converged answer): the plain
  // fixed point, held back where the throats dominate. damp follows the merit (switched
  // evolution relaxation): from 1, times the ratio of the last two merits, within DAMP_MIN and
  // DAMP_MAX. The phase ends once the merit is down by DAMP_GAIN, damp at DAMP_MIN, the change
  // times (1 + damp) below tol, or DAMP_TRY damped solves lowered the merit by less than
  // DAMP_SLOW; then an undamped solve, and Newton steps from it. The answer is accepted only
  // from an undamped solve, by the test above. Measured: the KGD case of examples/crack at
  // 240 x 240 (without the cavitation floor it now has) stopped at step 16 and runs through
  // with the damping (17 damped solves), not without it; the vertical well's high case with
  // the calibrated beams (packing seed 1)
  // stopped at step 87 and runs through by the new start alone. Damped from the first stall
  // instead, the low-viscosity case on packing seed 1 stopped at step 44 (its Newton steps
  // alone converge in 42 solves); without the DAMP_TRY test the KGD case of
  // unittest/test_crack.py (seed 1, step 10) crept at a merit of 8.3e-5 over 44 damped solves
  // (Newton alone: 18).
  // the second half of maxiter: the sequence starts again from the pressures it entered with,
  // and may now be damped
  const int second = couple_newton ? couple_max / 2 : couple_max;
  if (k + 1 == second) {
    p = seq_x0;
    damp_phase = acc_valid = false;
    nback = 0;
    damp = 0.0;
    return true;
  }
  bool entered = false;
  const bool stalled = acc_valid && merit > acc_merit && nback >= MAX_BACK;
  if (!damp_phase && couple_newton && stalled && k + 1 > second) {
    damp_phase = entered = true;
    damp_ref = 1.0;
    damp_merit = damp_start = merit;
    damp_count = 0;
  }
  if (damp_phase && !entered && damp_used == 0.0) {
    damp_phase = false;    // the undamped solve that ends a damped phase: Newton steps from here
    acc_valid = false;
  } else if (damp_phase) {
    bool slow = false;    // DAMP_TRY damped solves lowered the merit by less than DAMP_SLOW
    if (damp_used > 0.0) {
      if (damp_merit > 0.0 && merit > 0.0)
        damp_ref = std::min(std::max(damp_ref * merit / damp_merit, DAMP_MIN), DAMP_MAX);
      if (damp_count++ == 0) damp_check = merit;
      if (damp_count > DAMP_TRY) {
        slow = merit > DAMP_SLOW * damp_check;
        damp_check = merit;
        damp_count = 1;
      }
    }
    damp_merit = merit;
    const bool done = damp_used > 0.0 &&
        (merit < DAMP_GAIN * damp_start || damp_ref <= DAMP_MIN ||
         couple_change * (1.0 + damp_used) <= couple_tol || slow);
    damp = done ? 0.0 : damp_ref;
    floor_pressures();
    return true;
  }
  // Backtracking on the merit (the coupled residual at the state the relaxation reached): a
  // trial whose merit is above that of the last accepted state is replaced by one halfway
  // back to it (at most MAX_BACK times in a row). Measured on in.well, packing seed 3 at 4
  // times its injection rate: without it a crack that opens (its volume drawn from the matrix,
  // the pressure falls) and closes (the pressure rises again) cycles over four states.
  if (acc_valid && merit > acc_merit && nback < MAX_BACK) {
    nback++;
    back_lambda *= 0.5;
    for (int n = 0; n < nnodes; n++) p[n] = acc_x[n] + back_lambda * trial_step[n];
    floor_pressures();
    return true;
  }
  acc_valid = true;
  acc_merit = merit;
  acc_x = p_prev;
  nback = 0;
  back_lambda = 1.0;
  if (couple_newton) {
    newton_step(p_prev);
    account();
  }
  trial_step.resize(nnodes);
  for (int n = 0; n < nnodes; n++) trial_step[n] = p[n] - acc_x[n];
  return true;
}

/* the largest |pressure| of the pressure boundaries. A rate boundary's value is a rate, and its
   node's pressure is among p: until this was seen, the rates were taken for pressures in the
   scales of the coupling's test and of the cluster corrections (with the rates of
   examples/horizontal_well, 5 times its pressures, the coupling's test was 5 times looser) */
double FixHFRACFlow::fixed_pressure_max() const
{
  double m = 0.0;
  for (auto &bd : bnds)
    if (bd.fixed) m = std::max(m, std::fabs(bd.value));
  return m;
}

void FixHFRACFlow::couple_error(int k, double dp, double db)
{
  // the broken throat whose aperture changed the most in the most solves of the last sequence:
  // where it swings between two apertures, its relaxation under the pressures has two
  // equilibria, and no coupled answer lies on either (doc: Step cutting)
  std::string swing;
  int t_most = -1;
  double most = 0.0;
  for (auto &[t, sw] : seq_swing)
    if (sw[0] > most) most = sw[0], t_most = t;
  if (t_most >= 0) {
    const Throat &th = throats[t_most];
    double x = pore_cx[th.a], y = pore_cy[th.a];
    if (th.b >= 0) x = 0.5 * (x + pore_cx[th.b]), y = 0.5 * (y + pore_cy[th.b]);
    HFRAC_NS::Relaxer *relaxer = HFRAC_NS::find_relaxer(modify);
    const bool loose = relaxer && (relaxer->is_loose(th.ti) || relaxer->is_loose(th.tj));
    swing = fmt::format("; the largest change of aperture was in {} of the last {} solves at the "
                        "broken throat of atoms {} and {} near ({:.4g}, {:.4g}), its aperture "
                        "between {:.3g} and {:.3g}{}",
                        (int) most, k + 1, th.ti, th.tj, x, y, seq_swing[t_most][1],
                        seq_swing[t_most][2], loose ? ", at a disc of a loose piece" : "");
  }
  error->all(FLERR,
             "Fix hfrac/flow: the coupling with the relaxation did not converge at step {}: "
             "after {} solves the pressures changed by {:.3g} and the apertures by {:.3g} of "
             "their largest values (couple tol {:.3g}; the step cut {} times, to {:.3g} of "
             "its dt; below about fix hfrac/relax's tol the changes stop falling; see doc: "
             "Coupling, Step cutting){}",
             update->ntimestep, k + 1, dp, db, couple_tol, step_cuts, dt_flow / update->dt, swing);
}

/* ----------------------------------------------------------------------
   Monolithic relaxation (keyword monolithic; doc: Monolithic). The split above solves the
   flow at a geometry and relaxes the network under the resulting pressures held fixed; where
   the network under a fixed pressure has two equilibria (a throat shut under one pressure
   and wide open under a slightly lower one) and the coupled answer lies between them, held
   only by the fluid's volume, no sequence reaches it. Here the relaxation's unknowns carry
   the flow with them: every force evaluation solves the flow at the present geometry
   (solve_following: the fracture volumes of the discs' positions, no secant), and each Newton
   step of fix hfrac/relax solves (K - W P) du = F, W the pressure forces of a pressure change
   and P = -A^-1 dR/du the pressures' response to the displacements (dR: the open throats'
   volumes and fluxes, residual_change), by du = du0 + K^-1 W dp with du0 = K^-1 F and
   (I - P K^-1 W) dp = P du0 solved by GMRES in the pressures (step_force), each of its
   iterations one linear response of the network and one flow solve, as the coupling's Newton
   products.
------------------------------------------------------------------------- */

void FixHFRACFlow::solve_following()
{
  if (!built) return;
  update_apertures();
  if (following_solved && aperture == follow_b && open_dir == follow_dir) return;
  // the coupling's secants and their history are the split's: kept out of these solves
  std::vector<double> beta_kept(nnodes, 0.0);
  const std::vector<double> vf_last_kept = vf_last, p_used_last_kept = p_used_last;
  beta.swap(beta_kept);
  const bool secant_kept = secant_ok, damping_kept = damping;
  secant_ok = damping = false;
  follow_solve = true;
  solve();
  follow_solve = false;
  beta.swap(beta_kept);
  secant_ok = secant_kept;
  damping = damping_kept;
  vf_last = vf_last_kept;
  p_used_last = p_used_last_kept;
  follow_b = aperture;
  follow_dir = open_dir;
  following_solved = true;
  nfollow_solves++;
}

bool FixHFRACFlow::step_force(const std::vector<double> &du0, std::vector<double> &df)
{
  HFRAC_NS::Relaxer *relaxer = HFRAC_NS::find_relaxer(modify);
  if (!following || !relaxer || !forceflag || !built) return false;
  solve_following();    // A and p of the present geometry (as a rule the last solve's)
  std::vector<tagint> need;
  std::vector<int> loaded;
  response_discs(need, loaded);
  if (need.empty()) return false;    // no open throat: the pressures do not follow du
  std::vector<double> dr(nnodes, 0.0), rhs, dp;
  residual_change(du0, dt_flow, dr);
  apply_inverse(dr, rhs);
  for (double &e : rhs) e = -e;    // P du0
  // the last solve had no secant storage: the product without it
  auto op = [&](const std::vector<double> &v, std::vector<double> &out) {
    return newton_product(relaxer, need, loaded, false, v, out);
  };
  if (!gmres(op, rhs, dp)) return false;
  nfollow_newton++;
  change_force(loaded, dp, df);
  return true;
}

/* ----------------------------------------------------------------------
   Newton step of the coupling. The solve after a relaxation is a map x -> G(x) from the
   pressures x the geometry is in equilibrium with to new ones; its fixed point is the coupled
   answer. Its derivative needs the network's response to a pressure change v: forces
   dF = -grad(v) pi r^2 (the gradient samples), displacements du = K^-1 dF (fix hfrac/relax's
   stiffness, Relaxer::linear_response), aperture changes db = n . (du_j - du_i) of the open
   throats, and with them the changes of the fracture volumes and of the cubic-law fluxes,
   dR(v). Then G'(x) v = -A^-1 (dR(v) - beta v / dt), A the matrix of the last solve, and
   (I - G') d = G(x) - x is solved by GMRES (replicated vectors, at most NEWTON_KRYLOV
   iterations, to NEWTON_RTOL of the right-hand side), each iteration one mechanics solve and
   one flow solve. The relaxation then runs under x + d. Falls back to the plain fixed point
   (p = G(x)) when no stiffness is at hand.
------------------------------------------------------------------------- */

static constexpr int NEWTON_KRYLOV = 30;
static constexpr double NEWTON_RTOL = 1e-3;
static constexpr double NEWTON_REACH = 4.0;
static constexpr double NEWTON_SCALE = 0.25;
static constexpr int NEWTON_FLOOR = 10;    // most candidates of the floor in a Newton step

// A^-1 w, A the scaled matrix of the last solve (w and out replicated, by node)
void FixHFRACFlow::apply_inverse(const std::vector<double> &w, std::vector<double> &out)
{
  const int nrow = iupper - ilower + 1;
  std::vector<double> b(nrow), y(nrow, 0.0), mine(nrow);
  for (int r = 0; r < nrow; r++) {
    const int n = node_of_row[ilower + r];
    b[r] = w[n] / std::sqrt(diag_last[n]);
  }
  int its;
  double rr;
  std::string msg;
  solve_scaled(b, y, its, rr, msg);
  for (int r = 0; r < nrow; r++) mine[r] = y[r] / std::sqrt(diag_last[node_of_row[ilower + r]]);
  const auto all = allgatherv(mine, MPI_DOUBLE, world);
  out.assign(nnodes, 0.0);
  for (int r = 0; r < nrows; r++) out[node_of_row[r]] = all[r];
}

// the discs of the open broken throats (where a response is read), and my discs whose force
// stencil reaches an unknown of the system (every node with matrix flow, else the fractures'
// nodes: a pressure change elsewhere is 0 and gives them no force)
void FixHFRACFlow::response_discs(std::vector<tagint> &need, std::vector<int> &loaded) const
{
  const tagint ntag = sample_ptr.size() - 2;
  need.clear();
  for (int t = 0; t < nthroats; t++)
    if (broken[t] && (open_dir[2 * t] != 0.0 || open_dir[2 * t + 1] != 0.0))
      need.push_back(throats[t].ti), need.push_back(throats[t].tj);
  loaded.clear();
  for (int i = 0; i < atom->nlocal; i++) {
    const tagint t = atom->tag[i];
    if (t > ntag || !(atom->mask[i] & groupbit) || atom->nspecial[i][0] == 0) continue;
    if (t + 1 >= (tagint) force_ptr.size()) continue;
    bool reach = matrixflow;
    for (int k = force_ptr[t]; !reach && k < force_ptr[t + 1]; k++)
      reach = force_node[k] >= 0 && row_of_node[force_node[k]] >= 0;
    if (reach) loaded.push_back(i);
  }
}

// the pressure forces of a pressure change v (by node) on the loaded discs, by tag, summed
// over the ranks
void FixHFRACFlow::change_force(const std::vector<int> &loaded, const std::vector<double> &v,
                                std::vector<double> &f) const
{
  const tagint ntag = sample_ptr.size() - 2;
  std::vector<double> floc(2 * (ntag + 1), 0.0);
  for (int i : loaded) disc_force(atom->tag[i], &v, &floc[2 * atom->tag[i]]);
  f.resize(floc.size());
  MPI_Allreduce(floc.data(), f.data(), floc.size(), MPI_DOUBLE, MPI_SUM, world);
}

// the change of the flow equations' residual, dr (by node, added to), of the disc
// displacements du (by tag): the open broken throats' fracture volumes (their rate over dt)
// and cubic-law fluxes, at the present pressures
void FixHFRACFlow::residual_change(const std::vector<double> &du, double dt,
                                   std::vector<double> &dr) const
{
  for (int t = 0; t < nthroats; t++) {
    if (!broken[t] || (open_dir[2 * t] == 0.0 && open_dir[2 * t + 1] == 0.0)) continue;
    const Throat &th = throats[t];
    const double db = open_dir[2 * t] * (du[2 * th.tj] - du[2 * th.ti]) +
        open_dir[2 * t + 1] * (du[2 * th.tj + 1] - du[2 * th.ti + 1]);
    const double dv = fstore * db * th.len / dt;
    const double b = aperture[t];
    // a throat held open at a loose disc: its conductance does not follow the opening
    const double dT = !b_loose.empty() && b_loose[t] > b
        ? 0.0
        : (lambda / kmatrix) * 3.0 * b * b / (12.0 * th.len) * db;
    if (th.b == NOFLOW) continue;
    const double po = th.b >= 0 ? p[th.b] : bnds[FIXED - th.b].value;
    const double dflux = dT * (p[th.a] - po);
    if (th.b >= 0) {
      dr[th.a] += 0.5 * dv + dflux;
      dr[th.b] += 0.5 * dv - dflux;
    } else
      dr[th.a] += dv + dflux;
  }
}

// (I - G') v, the operator of the coupling's Newton steps: the network's linear response to
// the pressure forces of v (read at need), the change of the flow equations' residual it
// makes, A^-1 of that, plus v; with_beta: the secant storage of the last solve's A taken out
// again (the split's solves carry it, solve_following's do not)
bool FixHFRACFlow::newton_product(HFRAC_NS::Relaxer *relaxer, const std::vector<tagint> &need,
                                  const std::vector<int> &loaded, bool with_beta,
                                  const std::vector<double> &v, std::vector<double> &out)
{
  std::vector<double> f, du, dr(nnodes, 0.0);
  change_force(loaded, v, f);
  if (!relaxer->linear_response(f, du, &need)) return false;
  if (with_beta)
    for (int n = 0; n < nnodes; n++) dr[n] = -beta[n] * v[n] / dt_flow;
  residual_change(du, dt_flow, dr);
  apply_inverse(dr, out);
  for (int n = 0; n < nnodes; n++) out[n] += v[n];
  return true;
}

// GMRES on op(d) = rhs from d = 0 (replicated vectors, at most NEWTON_KRYLOV iterations, to
// NEWTON_RTOL of rhs); false without an answer or when op fails
bool FixHFRACFlow::gmres(
    const std::function<bool(const std::vector<double> &, std::vector<double> &)> &op,
    const std::vector<double> &rhs, std::vector<double> &d)
{
  const int n = rhs.size(), m = NEWTON_KRYLOV;
  auto dot = [&](const std::vector<double> &a, const std::vector<double> &b) {
    double s = 0.0;
    for (int q = 0; q < n; q++) s += a[q] * b[q];
    return s;
  };
  d.assign(n, 0.0);
  const double beta0 = std::sqrt(dot(rhs, rhs));
  if (!(beta0 > 0.0)) return false;
  std::vector<std::vector<double>> V(1, rhs);
  for (double &e : V[0]) e /= beta0;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m + 1, m);
  std::vector<double> w;
  int k = 0;
  double res = beta0;
  Eigen::VectorXd y;
  for (; k < m && res > NEWTON_RTOL * beta0; k++) {
    if (!op(V[k], w)) return false;
    for (int j = 0; j <= k; j++) {    // modified Gram-Schmidt
      H(j, k) = dot(w, V[j]);
      for (int q = 0; q < n; q++) w[q] -= H(j, k) * V[j][q];
    }
    H(k + 1, k) = std::sqrt(dot(w, w));
    // the least-squares residual of the Hessenberg system
    Eigen::VectorXd g = Eigen::VectorXd::Zero(k + 2);
    g[0] = beta0;
    y = H.topLeftCorner(k + 2, k + 1).colPivHouseholderQr().solve(g);
    res = (g - H.topLeftCorner(k + 2, k + 1) * y).norm();
    if (!(H(k + 1, k) > 1e-14 * beta0)) {
      k++;
      break;
    }
    for (double &e : w) e /= H(k + 1, k);
    V.push_back(w);
  }
  newton_krylov += k;
  if (k == 0 || !y.allFinite()) return false;
  for (int j = 0; j < k; j++)
    for (int q = 0; q < n; q++) d[q] += y[j] * V[j][q];
  return true;
}

void FixHFRACFlow::newton_step(const std::vector<double> &x)
{
  HFRAC_NS::Relaxer *relaxer = HFRAC_NS::find_relaxer(modify);
  if (!relaxer || !forceflag) return;
  std::vector<tagint> need;
  std::vector<int> loaded;
  response_discs(need, loaded);
  auto krylov = [&](const std::vector<double> &rhs, std::vector<double> &d) {
    return gmres(
        [&](const std::vector<double> &v, std::vector<double> &out) {
          return newton_product(relaxer, need, loaded, true, v, out);
        },
        rhs, d);
  };
  const int n = nnodes;
  std::vector<double> f(n), d;
  for (int q = 0; q < n; q++) f[q] = p[q] - x[q];
  if (!krylov(f, d)) return;
  // a trust region: the step changes no pressure by more than NEWTON_REACH times the fixed
  // point's largest change or NEWTON_SCALE of the largest pressure. A disc held by one beam
  // is nearly a mechanism; its response makes the linearised step huge, and the relaxation
  // under it failed (the vertical well of examples/vertical_well at step 17: external load
  // 46 f_ref on the disc). Returns the step's fraction kept and its largest change.
  auto trust = [&](const std::vector<double> &dd, double &dmax) {
    double fmax = 0.0, pmax = 0.0;
    dmax = 0.0;
    for (int q = 0; q < n; q++) {
      dmax = std::max(dmax, std::fabs(dd[q]));
      fmax = std::max(fmax, std::fabs(f[q]));
      pmax = std::max(pmax, std::fabs(x[q]));
    }
    const double reach = std::max(NEWTON_REACH * fmax, NEWTON_SCALE * pmax);
    return dmax > reach ? reach / dmax : 1.0;
  };
  if (cavitation) {
    // Where the map's derivative exceeds 1 (a throat that opens under its own pressure draws
    // fluid faster than its volume grows), the Newton step heads for a solution below the
    // cavitation floor; when the floor takes away more than half of it, the plain fixed-point
    // step (p = G(x)) is taken instead (examples/vertical_well, lowvisc at step 17: the
    // projection on the floor and the solve alternated). Decided on the step as solved, blind
    // to the floor: decided on the step of the complementarity problem below, lowvisc on
    // packing seeds 1 and 2 stopped with the coupling error at steps 17 and 18.
    double dmax0;
    const double cut0 = trust(d, dmax0);
    double kept = 0.0;
    for (int q = 0; q < n; q++)
      kept = std::max(kept, std::fabs(std::max(x[q] + cut0 * d[q], p_cav) - x[q]));
    if (kept < 0.5 * cut0 * dmax0) {
      for (int q = 0; q < n; q++) p[q] = x[q] + f[q];
      floor_pressures();
      newton_fixed++;
      return;
    }
    // The floor in the step: a step blind to it took a free node next to a filling void far
    // below it; projected on the floor, the next solve freed the node again and the coupling
    // cycled (examples/vertical_well, high case on packing seed 3, step 31). Here the step
    // solves the linearised problem with its complementarity: a fluid supply s_c (the void's)
    // at a candidate node c changes the solve by A^-1 e_c s_c and the step by s_c col_c,
    // col_c = (I - G')^-1 A^-1 e_c (one GMRES each), so d = d0 + sum_c s_c col_c with, per
    // candidate, x_c + d_c >= P, s_c >= 0 and s_c (x_c + d_c - P) = 0: a linear
    // complementarity problem in the candidates, R s = P - (x + d0) on the held ones, solved by
    // trying their subsets. The solution taken: no free candidate below the floor (holding all
    // of them always is one), then the least negative supply (none where the problem has a
    // solution; the linearised flow and mechanics need not be monotone: there, a supply lowered
    // the node's own pressure, R(c, c) < 0), then the fewest held. The candidates are the free
    // nodes that a step takes below the floor, added until none is (at most NEWTON_FLOOR;
    // nodes the last solve pinned stay at the floor: each solve frees a node whose void fills).
    const std::vector<double> d0 = d;
    std::vector<int> cand;
    std::vector<std::vector<double>> col;
    std::vector<char> held;    // per candidate: held at the floor by the solution taken
    double pscale = std::fabs(p_cav);
    for (int q = 0; q < n; q++) pscale = std::max(pscale, std::fabs(x[q]));
    const double eps = 1e-10 * pscale;
    while (true) {
      std::vector<int> below;
      for (int q = 0; q < n; q++)
        if (pin[q] == 0.0 && (matrixflow || row_of_node[q] >= 0) && x[q] + d[q] < p_cav - eps &&
            std::find(cand.begin(), cand.end(), q) == cand.end())
          below.push_back(q);
      if (below.empty() || (int) (cand.size() + below.size()) > NEWTON_FLOOR) break;
      for (int q : below) {
        std::vector<double> e(n, 0.0), z, c;
        e[q] = 1.0;
        apply_inverse(e, z);
        if (!krylov(z, c)) return;
        cand.push_back(q);
        col.push_back(c);
        newton_floor++;
      }
      const int nc = cand.size();
      Eigen::MatrixXd R(nc, nc);
      Eigen::VectorXd r0(nc);
      for (int i = 0; i < nc; i++) {
        r0[i] = x[cand[i]] + d0[cand[i]] - p_cav;
        for (int j = 0; j < nc; j++) R(i, j) = col[j][cand[i]];
      }
      int best = -1, best_count = nc + 1;
      double best_viol = INFINITY;
      Eigen::VectorXd best_s = Eigen::VectorXd::Zero(nc);
      for (int mask = 0; mask < (1 << nc); mask++) {
        std::vector<int> h;
        for (int i = 0; i < nc; i++)
          if (mask & (1 << i)) h.push_back(i);
        Eigen::VectorXd sh = Eigen::VectorXd::Zero(nc);
        if (!h.empty()) {
          Eigen::MatrixXd Rh(h.size(), h.size());
          Eigen::VectorXd bh(h.size());
          for (size_t i = 0; i < h.size(); i++) {
            bh[i] = -r0[h[i]];
            for (size_t j = 0; j < h.size(); j++) Rh(i, j) = R(h[i], h[j]);
          }
          const Eigen::VectorXd v = Rh.colPivHouseholderQr().solve(bh);
          if (!v.allFinite()) continue;
          for (size_t i = 0; i < h.size(); i++) sh[h[i]] = v[i];
        }
        const Eigen::VectorXd pc = r0 + R * sh;
        bool below_floor = false;
        double viol = 0.0;    // negative supplies, as pressures (by the diagonal of R)
        for (int i = 0; i < nc; i++) {
          if (!(mask & (1 << i)) && pc[i] < -eps) below_floor = true;
          viol = std::max(viol, -sh[i] * std::fabs(R(i, i)));
        }
        if (below_floor) continue;
        const int count = h.size();
        if (viol < best_viol - eps || (viol <= best_viol + eps && count < best_count)) {
          best = mask;
          best_count = count;
          best_viol = viol;
          best_s = sh;
        }
      }
      if (best < 0) break;
      d = d0;
      held.assign(nc, 0);
      for (int j = 0; j < nc; j++) {
        held[j] = (best >> j) & 1;
        for (int q = 0; q < n; q++) d[q] += best_s[j] * col[j][q];
      }
    }
    for (size_t j = 0; j < held.size(); j++)
      if (held[j]) d[cand[j]] = p_cav - x[cand[j]];    // at the floor, not a rounding off it
  }
  double dmax;
  const double cut = trust(d, dmax);
  if (cut < 1.0) newton_cut++;
  for (int q = 0; q < n; q++) p[q] = x[q] + cut * d[q];
  floor_pressures();
}

/* Balance with the geometry: the step's injected - outflow - matrix storage against the change
   of the fracture volume of the discs' positions at the end of the step (not the volume the
   solve accounted for). It measures what the pressure solve does not: the lag between the
   fracture volume the flow saw and the one the relaxation produced (the whole coupling error
   of couple no; about couple tol with coupling). */
void FixHFRACFlow::end_of_step()
{
  following = false;    // the step is relaxed: its flow is not solved again (monolithic)
  if (!built) return;
  update_apertures();
  fracture_volumes();
  // the fluid's volume: the fractures' less the voids at the cavitation floor
  double vg = 0.0;
  for (double v : vf) vg += v;
  for (double l : lag) vg -= l;
  const double inj = tot.injected - tot_step.injected, out = tot.outflow - tot_step.outflow,
               dm = tot.matrix - tot_step.matrix, dv = vg - vg_end;
  const double scale =
      std::max({std::fabs(inj), std::fabs(out), std::fabs(dm), std::fabs(dv), 1e-300});
  geo_error = std::fabs(inj - out - dm - dv) / scale;
  vg_end = vg;
  check_suction();
  // the step's files: its last pressures with the geometry and the broken beams it ends with
  // (written at the last solve before, a couple no run's frames missed the breaks of their step)
  if (dump_every && update->ntimestep % dump_every == 0) write_dump();
}

/* ----------------------------------------------------------------------
   Without a cavitation floor the fluid can take any tension. A fracture that the fluid does
   not reach (a beam broken ahead of a tip, joined to no fluid) then keeps its fluid as it
   opens, its pressure falls to a suction that pulls its faces together, and the beams around
   it break by rotation, one after another. Measured on the KGD case of examples/crack at 240 x
   240 (without the floor, at 2.2 times its rate): two pores of such a crack at -0.11, a
   hundred times the crack's pressure, put forces of 0.1 on their discs; at its own rate 28
   beams broke so in one step, compressed by up to 7 %, and at 360 x 360 one wing ran to three
   times its length. Warned once, at the first converged state (or step end) with a suction of
   more than SUCTION_WARN of the largest pressure (a pre-cut crack 2 bond lengths ahead of a
   pressurised one: 0.47, unittest/test_crack.py; the KGD case above: 105).
------------------------------------------------------------------------- */

void FixHFRACFlow::check_suction()
{
  if (cavitation || suction_warned || !built) return;
  double pmax = 0.0, pmin = 0.0;
  int nmin = -1;
  for (int n = 0; n < npores; n++) {
    if (row_of_node[n] < 0) continue;    // not in the system (matrix no): no fluid there
    pmax = std::max(pmax, p[n]);
    if (p[n] < pmin) pmin = p[n], nmin = n;
  }
  for (auto &bd : bnds)
    if (bd.fixed) pmax = std::max(pmax, bd.value);
  if (nmin < 0 || !(pmax > 0.0) || pmin >= -SUCTION_WARN * pmax) return;
  suction_warned = true;
  if (comm->me == 0)
    error->warning(FLERR,
                   "Fix hfrac/flow: at step {} the fluid pressure of the pore at ({:.4g}, "
                   "{:.4g}) fell to {:.3g}, a suction of {:.2g} times the largest pressure: "
                   "it pulls a fracture the fluid has not reached shut; use cavitation P "
                   "where the fluid cannot hold such a tension (see doc: Cavitation)",
                   update->ntimestep, pore_cx[nmin], pore_cy[nmin], pmin, -pmin / pmax);
}

// apertures of the broken throats, computed by the owner of the lower-tag disc
void FixHFRACFlow::update_apertures()
{
  // loose open: the loose pieces of fix hfrac/relax (held or tethered where they came loose)
  HFRAC_NS::Relaxer *relaxer = loose_open ? HFRAC_NS::find_relaxer(modify) : nullptr;
  std::vector<double> mine;
  double **x = atom->x;
  for (int t = 0; t < nthroats; t++) {
    if (!broken[t]) continue;
    int i = atom->map(throats[t].ti);
    if (i < 0 || i >= atom->nlocal) continue;
    int j = atom->map(throats[t].tj);
    if (j < 0)
      error->one(FLERR,
                 "Fix hfrac/flow: the discs {} and {} of a broken bond are further apart than "
                 "the ghost cutoff; increase comm_modify cutoff",
                 throats[t].ti, throats[t].tj);
    j = domain->closest_image(i, j);
    const double dx = x[j][0] - x[i][0], dy = x[j][1] - x[i][1];
    const double d = std::sqrt(dx * dx + dy * dy);
    mine.push_back(t);
    mine.push_back(std::max(d - throats[t].width, 0.0) + bres);
    // the opening direction of an open throat (d >= d0: a cut bond at its stress-free length
    // opens under pressure), else 0: the aperture's derivative
    const bool open = d >= throats[t].width * (1.0 - 1e-9);    // not decided by rounding
    mine.push_back(open ? dx / d : 0.0);
    mine.push_back(open ? dy / d : 0.0);
    const bool at_loose =
        relaxer && (relaxer->is_loose(throats[t].ti) || relaxer->is_loose(throats[t].tj));
    mine.push_back(at_loose ? std::min(atom->radius[i], atom->radius[j]) : 0.0);
  }
  const auto all = allgatherv(mine, MPI_DOUBLE, world);
  std::fill(aperture.begin(), aperture.end(), 0.0);
  open_dir.assign(2 * nthroats, 0.0);
  b_loose.assign(nthroats, 0.0);
  nloose_open = 0;
  for (size_t k = 0; k < all.size(); k += 5) {
    const int t = (int) all[k];
    aperture[t] = all[k + 1];
    open_dir[2 * t] = all[k + 2];
    open_dir[2 * t + 1] = all[k + 3];
    b_loose[t] = all[k + 4];
    nloose_open += b_loose[t] > aperture[t];
  }
}

// fstore times the volume b l of each broken throat, halved between its two pores
void FixHFRACFlow::fracture_volumes()
{
  vf.assign(nnodes, 0.0);
  if (fstore == 0.0) return;
  for (int t = 0; t < nthroats; t++)
    if (broken[t]) {
      const Throat &th = throats[t];
      const double v = fstore * aperture[t] * th.len;
      if (th.b >= 0) {
        vf[th.a] += 0.5 * v;
        vf[th.b] += 0.5 * v;
      } else
        vf[th.a] += v;
    }
}

double FixHFRACFlow::conductance(int t) const
{
  const Throat &th = throats[t];
  const double tm = matrixflow ? th.tm : 0.0;
  if (!broken[t]) return tm;
  const double b = b_loose.empty() ? aperture[t] : std::max(aperture[t], b_loose[t]);
  return tm + (lambda / kmatrix) * b * b * b / (12.0 * th.len);
}

double FixHFRACFlow::node_value(int node) const
{
  return node >= 0 ? p[node] : bnds[FIXED - node].value;
}

/* ----------------------------------------------------------------------
   one backward Euler step from p_start
------------------------------------------------------------------------- */

/* ----------------------------------------------------------------------
   Cavitation (cavitation P): the fluid pressure cannot fall below P. Where a crack opens faster
   than the fluid can follow (a viscous fluid, the tips of a fracture in impermeable rock) the
   pressure would otherwise fall to a suction that pulls the crack shut, the opening and closing
   of the tip throats then alternate and the coupling does not converge (examples/vertical_well:
   tip pores at -1.3 times the wellbore pressure, the coupling cycling over five states). The
   opening then holds a void (the fluid lag) at the floor. Per node: p >= P, void L >= 0, and
   L (p - P) = 0, with the mass balance storage + (V - L) - (V0 - L0) = fluxes + sources. The
   node's equation is solved with p held at P by a pin, a storage PIN times its diagonal
   centred on P: the pin's supply pin (P - p) is L. After each solve a free node below P is
   pinned, a pinned node whose L would be negative (its void is filled) is freed, and the
   system is solved again until the set stands. A node changes at most 3 times in a solve (see
   below), so the rounds end; they are bounded by MAX_CAV plus 3 per node pinned at some point.
   A pinned node learns that fluid has reached it only once its neighbour is freed: where a
   fluid front fills a lag of n nodes in one solve, they are freed one per round (the KGD case
   of examples/crack at 240 x 240: up to 74 rounds, 122 at 360 x 360 on packing 2; the fixed
   bound of 50 it had stopped the first at step 39, and the 360 x 360 one at step 27).
------------------------------------------------------------------------- */

static constexpr double PIN = 1e8;

// the pressures that a Newton step or a backtracking (not a solve) sets are projected on the
// floor: below it the relaxation ran under a suction that no solve gives (examples/vertical_well,
// lowvisc at step 17: a tip pore at -0.3 times the wellbore pressure, the coupling cycling)
void FixHFRACFlow::floor_pressures()
{
  if (!cavitation) return;
  for (int n = 0; n < nnodes; n++) p[n] = std::max(p[n], p_cav);
}
static constexpr int MAX_CAV = 50;
// the largest negative void, of the fluid it holds, of a node kept at the floor after cycling
static constexpr double CAV_KEPT_MAX = 1e-6;

int FixHFRACFlow::cavitation_update(const std::vector<double> &tdiag)
{
  const double dt = dt_flow;
  double pscale = std::fabs(p_cav);
  for (int n = 0; n < nnodes; n++) pscale = std::max(pscale, std::fabs(p[n]));
  // a node is pinned, or freed, once it is beyond the floor by more than the solve's
  // rounding: at the floor itself a node freed and pinned by turns (examples/vertical_well,
  // lowvisc at step 60: one node, 50 solves)
  const double eps = 1e-10 * pscale;
  // A node pinned a second time stays pinned for the rest of this solve, so each node changes
  // at most 3 times and the rounds end. A safeguard: a node at the floor with no supply to
  // speak of (p = P and void 0 at once) may be pinned when free, its pressure below P by more
  // than eps, and then read a void, from the pin's leak of about 1e-18 of the pressures, of
  // the sign of the solve's rounding there, and be freed and pinned by turns (as the lowvisc
  // node above was before eps). Pinned, its void is that rounding (checked below). No run of
  // the examples keeps a node (the KGD cases of examples/crack, the vertical well's cases).
  if (cav_rounds == 0) {
    cav_flips.assign(nnodes, 0);
    cav_touched = 0;
    for (int n = 0; n < nnodes; n++) cav_touched += pin[n] > 0.0;
  }
  int changed = 0;
  for (int n = 0; n < nnodes; n++) {
    if (!matrixflow && row_of_node[n] < 0) continue;    // not in the system
    if (pin[n] == 0.0 && p[n] < p_cav - eps) {
      pin[n] = PIN * (storage0[n] + beta[n] + tdiag[n] * dt);
      changed++;
      if (cav_flips[n]++ == 0) cav_touched++;
    } else if (pin[n] > 0.0 && p[n] > p_cav + eps / PIN) {
      if (cav_flips[n] >= 3) {
        if (cav_flips[n]++ > 3) continue;
        // its void, of the fluid it holds (fractures and pores at the pressure scale): the
        // rounding, or a cycle that this rule must not hide
        const double v = pin[n] * (p_cav - p[n]) / std::max(vf[n] + storage0[n] * pscale, 1e-300);
        if (v < -CAV_KEPT_MAX)
          error->all(FLERR,
                     "Fix hfrac/flow: the set of nodes at the cavitation pressure cycles at "
                     "step {}: a node kept at the floor has a void of {:.3g} of its fluid",
                     update->ntimestep, v);
        cav_kept++;
        cav_kept_void = std::min(cav_kept_void, v);
        continue;
      }
      pin[n] = 0.0;
      changed++;
      cav_flips[n]++;
    }
  }
  return changed;
}

void FixHFRACFlow::solve()
{
  following_solved = false;
  const double dt = dt_flow;
  time = time_start + dt;
  double t0 = MPI_Wtime();
  double t_refine = 0.0;    // refinement solves since t0: in the Krylov (or direct) time already
  update_apertures();

  std::vector<double> T(nthroats);
  for (int t = 0; t < nthroats; t++) T[t] = conductance(t);
  fracture_volumes();
  // the present geometry is in equilibrium with the pressures of the last solve (the last
  // relaxation applied their forces); the fracture volume is linearised about them,
  // V(p) = vf + beta (p - p_used), with beta the secant compliance of the last two solves of
  // a coupling sequence (see relaxed)
  p_used = p;
  if ((int) beta.size() != nnodes) beta.assign(nnodes, 0.0);
  if (secant_ok) {
    double pscale = 0.0;
    for (int n = 0; n < nnodes; n++) pscale = std::max(pscale, std::fabs(p_used[n]));
    // Measured on in.well, packing seeds 1-10: keeping the last value where the secant is
    // negative, or the largest one of the sequence, and leaving out nodes whose throats opened
    // or closed in between, each failed on seeds that this rule runs through
    // A node at the cavitation floor in either solve keeps its beta: its pressure there is
    // the floor's (or the pin's leak below it, about 1e-9 of the pressures), not a response of
    // its volume, and a secant over it was 1e4-1e6 (fstore 0.03: 1e-3 to 1e-1 is usual). Such
    // a beta holds a freed node near the floor as a huge storage: the vertical well's high
    // case at 40 x 40 needed up to 16 solves in a sequence on packing seed 2, 5 with this rule
    // (packings 1-7: 5), and on a node just above the floor beta (p - p_used) put the balance
    // f_flow[15] off by 8e-4 (in.well at 20 times its rate, packing seed 9; 6e-9 with it).
    // (Pins that followed their node's beta were tried too; with this rule and the void's
    // accounting in account() they are not needed.)
    for (int n = 0; n < nnodes; n++) {
      if (cavitation && std::min(p_used[n], p_used_last[n]) <= p_cav) continue;
      const double dp = p_used[n] - p_used_last[n];
      if (std::fabs(dp) > SECANT_DP * pscale) {
        beta[n] = std::max((vf[n] - vf_last[n]) / dp, 0.0);
        secant_known = true;
      }
    }
  }
  compliance_floor();
  vf_last = vf;
  p_used_last = p_used;
  // the damping of a stalled coupling sequence (relaxed): an extra compliance centred on
  // p_used, taken out again when the solve returns
  std::vector<double> extra;
  if (damping && damp > 0.0) {
    extra.assign(nnodes, 0.0);
    for (int t = 0; t < nthroats; t++) {
      const Throat &th = throats[t];
      if (th.b == NOFLOW) continue;
      extra[th.a] += damp * T[t] * dt;
      if (th.b >= 0) extra[th.b] += damp * T[t] * dt;
    }
    for (int n = 0; n < nnodes; n++) beta[n] += extra[n];
  }
  struct Undamp {
    std::vector<double> &beta, &extra;
    ~Undamp()
    {
      for (size_t n = 0; n < extra.size(); n++) beta[n] -= extra[n];
    }
  } undamp{beta, extra};

  std::vector<double> diag(nnodes), rhs(nnodes), Q(nnodes, 0.0);
  for (auto &s : sources) Q[s.node] += s.rate;
  for (auto &b : bnds)
    if (!b.fixed) Q[b.node] += b.value;
  for (int n = 0; n < nnodes; n++) {
    diag[n] = (storage0[n] + beta[n]) / dt;
    rhs[n] = (storage0[n] * p_start[n] + beta[n] * p_used[n]) / dt + Q[n] -
        (vf[n] - vf_start[n]) / dt - lag_start[n] / dt;
  }
  // the throats' part of the diagonal, for the pins of cavitation
  std::vector<double> tdiag(nnodes, 0.0);
  for (int t = 0; t < nthroats; t++) {
    const Throat &th = throats[t];
    if (th.b == NOFLOW) continue;
    diag[th.a] += T[t];
    tdiag[th.a] += T[t];
    if (th.b >= 0) {
      diag[th.b] += T[t];
      tdiag[th.b] += T[t];
    } else
      rhs[th.a] += T[t] * bnds[FIXED - th.b].value;
  }
  // pins of the nodes held at the cavitation floor, PIN times the rest of their diagonal
  std::vector<double> diag_free, rhs_free;    // kept only with cavitation
  if (cavitation) {
    diag_free = diag;
    rhs_free = rhs;
  }
  auto pin_rows = [&]() {
    for (int n = 0; n < nnodes; n++) {
      diag[n] = diag_free[n] + pin[n] / dt;
      rhs[n] = rhs_free[n] + pin[n] * p_cav / dt;
    }
  };
  if (cavitation) pin_rows();
  for (int n = 0; n < nnodes; n++)
    if (!(diag[n] > 0.0)) {
      if (!matrixflow && n >= npores)
        error->all(FLERR,
                   "Fix hfrac/flow: with matrix no the wellbore (node {}) has no broken "
                   "throat to flow into at step {} and no storage (boundary rate store)",
                   n, update->ntimestep);
      error->all(FLERR, "Fix hfrac/flow: node {} has no storage and no conductance", n);
    }
  // the residual of the coupled equations at the entry state (pressures p = p_used, the
  // geometry in equilibrium with them; beta drops out there), scaled: the merit of the
  // coupling iteration (relaxed). With cavitation a node's part is the natural residual of its
  // complementarity, min((p - P) D, -r) with D its diagonal without a pin and r its mass
  // residual without the pin's supply (a void: -r dt >= 0 at p = P): it depends on the state
  // only. With the pins of the last solve in it (before) a node held at the floor counted as
  // about 1e8 D (p - P) whatever its imbalance, so the backtracking judged a state by the pins
  // of the solve before it (examples/vertical_well, high case on packing seed 3, step 31:
  // a node just above the floor, held by the solve before, made its state look 2 times better
  // than the trials next to it)
  // the sources of the exact residual: injection, fracture storage and the voids at the start
  std::vector<double> src(nnodes);
  for (int n = 0; n < nnodes; n++) src[n] = Q[n] - (vf[n] - vf_start[n]) / dt - lag_start[n] / dt;
  {
    std::vector<double> r0(nnodes);
    exact_residual(T, src, r0, false);
    entry_merit = 0.0;
    if (cavitation)
      for (int n = 0; n < nnodes; n++) {
        const double m = std::min((p[n] - p_cav) * diag_free[n], -r0[n]);
        entry_merit += m * m / diag_free[n];
      }
    else
      for (int n = 0; n < nnodes; n++) entry_merit += r0[n] * r0[n] / diag[n];
    entry_merit = std::sqrt(entry_merit);
  }

  // Cavitation: the active set of the nodes held at the floor, updated after each solve until
  // it stands (see the comment at cavitation_update)
  for (cav_rounds = 0;; cav_rounds++) {
    // my rows, scaled to unit diagonal: D^-1/2 A D^-1/2 y = D^-1/2 b, p = D^-1/2 y
    const int nrow = iupper - ilower + 1;
    std::vector<int> rowptr, cols;
    std::vector<double> vals, b(nrow), y(nrow);
    scaled_rows(ilower, iupper, T, diag, rowptr, cols, vals);
    direct.reset();    // a factor of the matrix before
    for (int r = 0; r < nrow; r++) {
      const int n = node_of_row[ilower + r];
      const double sn = 1.0 / std::sqrt(diag[n]);
      b[r] = rhs[n] * sn;
      y[r] = p[n] / sn;
    }

    // the iterations compared are those of the solves themselves, not of their refinements
    bool setup = reuse == 0 || dt != dt_setup || changed_since_setup >= reuse ||
        krylov_iter > std::max(2 * setup_iter, setup_iter + 10);
    if (setup) {
      nsetup++;
      dt_setup = dt;
      changed_since_setup = 0;
    }
    solver->set_matrix(rowptr, cols, vals, setup);
    diag_last = diag;
    const double t1 = MPI_Wtime();
    time_assemble += t1 - t0 - t_refine;
    std::string msg;
    // a failed solve with a reused preconditioner is retried with a new one before it stops
    int err = solver->solve(b, y, last_iter, last_relres, msg), anyerr;
    MPI_Allreduce(&err, &anyerr, 1, MPI_INT, MPI_MAX, world);
    if (anyerr && !setup) {
      nretry++;
      nsetup++;
      dt_setup = dt;
      changed_since_setup = 0;
      setup = true;
      solver->set_matrix(rowptr, cols, vals, true);
      for (int r = 0; r < nrow; r++) {
        const int n = node_of_row[ilower + r];
        y[r] = p[n] * std::sqrt(diag[n]);
      }
      err = solver->solve(b, y, last_iter, last_relres, msg);
      MPI_Allreduce(&err, &anyerr, 1, MPI_INT, MPI_MAX, world);
    }
    // the reference count: the first solve with this hierarchy that iterated at all (one
    // whose start was its answer, as before any injection, says nothing of the hierarchy; taken
    // as the reference it set one AMG setup too many in bench/results/flow_perf at 2 ranks)
    krylov_iter = last_iter;
    if (setup || setup_iter == 0) setup_iter = last_iter;
    // a solve that fails with a new preconditioner too falls back to a direct one: every
    // rank factors the whole scaled matrix (Eigen's simplicial LDL^T; the same on any rank
    // count), kept for this matrix's refinements and linear responses. Seen in the paper's
    // scheme (examples/vertical_well, half rate on packings 2 and 3): PCG after a new AMG
    // setup stalled at a relative residual of 3.8e-8 against tol 1e-12 and stopped the run
    if (anyerr) {
      const std::string why = fmt::format("{}: relative residual {:.3g} after {} iterations", msg,
                                          last_relres, last_iter);
      if (!factor_direct(T, diag))
        error->all(FLERR,
                   "Fix hfrac/flow: the {} solve failed at step {} ({}, tol {:.3g}) and so did "
                   "the direct solve it fell back to",
                   method == LinearSolver::PCG ? "PCG" : "GMRES", update->ntimestep, why, tol);
      ndirect++;
      if (ndirect == 1 && comm->me == 0)
        error->warning(FLERR,
                       "Fix hfrac/flow: the {} solve failed at step {} ({}, tol {:.3g}) with a "
                       "new AMG setup; solved directly instead; further ones are counted at the "
                       "end of the run",
                       method == LinearSolver::PCG ? "PCG" : "GMRES", update->ntimestep, why, tol);
      solve_scaled(b, y, last_iter, last_relres, msg);
    }
    nsolve++;
    t0 = MPI_Wtime();
    t_refine = 0.0;
    gather_pressures(y, diag);

    // Iterative refinement with exact residuals and fracture-cluster corrections (see refine):
    // high-contrast cracks joined to no boundary are otherwise off by up to tol x the contrast
    double bnorm = 0.0;
    for (int n = 0; n < nnodes; n++) bnorm += rhs[n] * rhs[n] / diag[n];
    bnorm = std::sqrt(bnorm);
    const double cluster_tol = 10.0 * tol;
    std::vector<double> r(nnodes);
    double c = 0.0, last_rnorm = INFINITY;
    for (refine_rounds = 0;; refine_rounds++) {
      exact_residual(T, src, r);
      c = coarse_correction(T, r);
      if (c > 0.0) exact_residual(T, src, r);
      double rnorm = 0.0;
      for (int n = 0; n < nnodes; n++) rnorm += r[n] * r[n] / diag[n];
      rnorm = std::sqrt(rnorm);
      // converged; or at the rounding floor of the exact residual, which a refinement no longer
      // lowers (about 1e-12 of the right-hand side)
      if (c <= cluster_tol && (rnorm <= tol * bnorm || rnorm > 0.5 * last_rnorm)) break;
      last_rnorm = rnorm;
      if (refine_rounds == MAX_REFINE) {
        // Shortcut (documented): should the refinement converge too slowly, the solve stops
        // here, counted and reported, rather than stopping the run (not seen in the cases of
        // examples/flow nor in in.well on packing seeds 1-10)
        nshort++;
        worst_short = std::max(worst_short, rnorm / std::max(bnorm, 1e-300));
        if (nshort == 1 && comm->me == 0)
          error->warning(FLERR,
                         "Fix hfrac/flow: pressure solve left at residual {:.3g} of the "
                         "right-hand side (tol {:.3g}) after {} refinements at step {}; further "
                         "ones are counted at the end of the run",
                         rnorm / std::max(bnorm, 1e-300), tol, MAX_REFINE, update->ntimestep);
        break;
      }
      // correction: the scaled system with the residual as right-hand side, from zero
      for (int row = 0; row < nrow; row++) {
        const int n = node_of_row[ilower + row];
        b[row] = r[n] / std::sqrt(diag[n]);
        y[row] = 0.0;
      }
      int its;
      // a correction that stops short of tol relative to its own (rounding-sized) right-hand
      // side still lowers the residual: the loop judges it by the exact residual; only a
      // hypre error or a non-finite answer stops the run
      const double ts = MPI_Wtime();
      err = solve_scaled(b, y, its, last_relres, msg);
      t_refine += MPI_Wtime() - ts;
      last_iter += its;
      err = err && (msg != "not converged" || !std::isfinite(last_relres));
      MPI_Allreduce(&err, &anyerr, 1, MPI_INT, MPI_MAX, world);
      if (anyerr)
        error->all(FLERR,
                   "Fix hfrac/flow: the {} solve of a refinement failed at step {} ({}): relative "
                   "residual {:.3g}",
                   method == LinearSolver::PCG ? "PCG" : "GMRES", update->ntimestep, msg,
                   last_relres);
      const std::vector<double> p_old = p;
      std::fill(p.begin(), p.end(), 0.0);    // no correction of the nodes outside the system
      gather_pressures(y, diag);             // the correction, into p
      for (int n = 0; n < nnodes; n++) p[n] += p_old[n];
    }
    nrefine += refine_rounds;
    if (!cavitation) break;
    const int changed = cavitation_update(tdiag);
    cav_most = std::max(cav_most, cav_rounds + 1);
    if (!changed) break;
    if (cav_rounds + 1 >= MAX_CAV + 3 * cav_touched)
      error->all(FLERR,
                 "Fix hfrac/flow: the set of nodes at the cavitation pressure did not settle "
                 "in {} solves at step {} ({} changed in the last)",
                 cav_rounds + 1, update->ntimestep, changed);
    changed_since_setup += changed;
    pin_rows();
  }

  account();
  time_gather += MPI_Wtime() - t0 - t_refine;
  if (verify) verify_direct(diag, rhs);
}

/* the step's volumes and boundary flows at the present pressures p: after a solve, and after
   a Newton step of the coupling has moved p away from the solve's */
void FixHFRACFlow::account()
{
  const double dt = dt_flow;
  for (auto &bd : bnds) {
    bd.flow = bd.fixed ? 0.0 : bd.value;
    if (!bd.fixed) bd.pressure = p[bd.node];
  }
  for (int t = 0; t < nthroats; t++) {
    const Throat &th = throats[t];
    if (th.b < 0 && th.b != NOFLOW)
      bnds[FIXED - th.b].flow += conductance(t) * (bnds[FIXED - th.b].value - p[th.a]);
  }
  double inj = 0.0, out = 0.0, dm = 0.0, df = 0.0;
  for (auto &s : sources) inj += s.rate * dt;
  for (auto &bd : bnds) {
    if (bd.fixed)
      out -= bd.flow * dt;
    else
      inj += bd.flow * dt;
  }
  vf_acc.resize(nnodes);
  for (int n = 0; n < nnodes; n++) {
    if (pin[n] > 0.0) {
      // A node at the cavitation floor: its pressure is the floor's, so its fracture volume is
      // the geometry's, and the void takes what the fluid does not fill: what its pin supplies
      // (cavitation_update) less the solve's beta (p - p_used) there, which is beta times the
      // pin's leak below the floor (about 1e-9 of the pressures). Counted in the linearised
      // volume instead, with a secant beta of 1e4-1e5 at such a node, it put the volume the
      // solve accounts for off the relaxed geometry's by up to 1.8 % of the step's largest
      // term in the balance f_flow[15] (in.well with the floor, packing seed 2). The sum
      // vf_acc - lag, all that the next solve uses, is the same either way.
      vf_acc[n] = vf[n];
      lag[n] = pin[n] * (p_cav - p[n]) - beta[n] * (p[n] - p_used[n]);
    } else {
      vf_acc[n] = vf[n] + beta[n] * (p[n] - p_used[n]);
      lag[n] = 0.0;
    }
    dm += storage0[n] * (p[n] - p_start[n]);
    df += vf_acc[n] - lag[n] - (vf_start[n] - lag_start[n]);
  }
  tot.injected = tot_start.injected + inj;
  tot.outflow = tot_start.outflow + out;
  tot.matrix = tot_start.matrix + dm;
  tot.fracture = tot_start.fracture + df;
  const double scale =
      std::max({std::fabs(inj), std::fabs(out), std::fabs(dm), std::fabs(df), 1e-300});
  step_error = std::fabs(inj - out - dm - df) / scale;
}

/* The rows lo..hi of the scaled matrix D^-1/2 A D^-1/2 in CSR form, global column indices:
   unit diagonal, -T/sqrt(D_n D_other) for each throat to a node in the system. */
void FixHFRACFlow::scaled_rows(int lo, int hi, const std::vector<double> &T,
                               const std::vector<double> &diag, std::vector<int> &rowptr,
                               std::vector<int> &cols, std::vector<double> &vals) const
{
  rowptr.assign(hi - lo + 2, 0);
  cols.clear();
  vals.clear();
  std::vector<std::pair<int, double>> entries;
  for (int r = 0; r <= hi - lo; r++) {
    const int n = node_of_row[lo + r];
    const double sn = 1.0 / std::sqrt(diag[n]);
    entries.assign(1, {lo + r, 1.0});
    for (int k = node_throat_ptr[n]; k < node_throat_ptr[n + 1]; k++) {
      const Throat &th = throats[node_throat[k]];
      const int other = (th.a == n) ? th.b : th.a;
      if (other < 0 || row_of_node[other] < 0) continue;    // outside, or not in the system
      entries.emplace_back(row_of_node[other], -T[node_throat[k]] * sn / std::sqrt(diag[other]));
    }
    // one entry per column: a pore with two edges on a wellbore has two throats to its node,
    // and hypre's SetValues keeps only the last of two entries in one column (this dropped a
    // throat of such pores from the matrix before: 3 % residuals in in.well)
    std::sort(entries.begin(), entries.end(),
              [](const std::pair<int, double> &a, const std::pair<int, double> &b) {
                return a.first < b.first;
              });
    for (size_t q = 0; q < entries.size(); q++) {
      if (q > 0 && entries[q].first == entries[q - 1].first) {
        vals.back() += entries[q].second;
        continue;
      }
      cols.push_back(entries[q].first);
      vals.push_back(entries[q].second);
    }
    rowptr[r + 1] = cols.size();
  }
}

/* The direct fallback: the whole scaled matrix factored on every rank; false if the
   factorisation fails (the matrix is symmetric positive definite, so only on a breakdown) */
bool FixHFRACFlow::factor_direct(const std::vector<double> &T, const std::vector<double> &diag)
{
  std::vector<int> rowptr, cols;
  std::vector<double> vals;
  scaled_rows(0, nrows - 1, T, diag, rowptr, cols, vals);
  std::vector<Eigen::Triplet<double>> E;
  E.reserve(vals.size());
  for (int r = 0; r < nrows; r++)
    for (int q = rowptr[r]; q < rowptr[r + 1]; q++) E.emplace_back(r, cols[q], vals[q]);
  Eigen::SparseMatrix<double> A(nrows, nrows);
  A.setFromTriplets(E.begin(), E.end());
  const double t0 = MPI_Wtime();
  direct = std::make_unique<DirectFactor>();
  direct->ldlt.compute(A);
  time_direct += MPI_Wtime() - t0;
  if (direct->ldlt.info() != Eigen::Success) {
    direct.reset();
    return false;
  }
  return true;
}

/* A solve with the scaled matrix of the last assembly, my rows of b and x: by the direct
   factor where the iterative solve fell back to one, else by hypre (x: the initial guess) */
int FixHFRACFlow::solve_scaled(const std::vector<double> &b, std::vector<double> &x,
                               int &iterations, double &relres, std::string &message)
{
  if (!direct) return solver->solve(b, x, iterations, relres, message);
  const double t0 = MPI_Wtime();
  const auto ball = allgatherv(b, MPI_DOUBLE, world);
  Eigen::VectorXd xall = direct->ldlt.solve(Eigen::Map<const Eigen::VectorXd>(ball.data(), nrows));
  for (int r = 0; r <= iupper - ilower; r++) x[r] = xall[ilower + r];
  time_direct += MPI_Wtime() - t0;
  iterations = 0;
  relres = 0.0;
  message.clear();
  const int bad = xall.allFinite() ? 0 : 1;
  if (bad) message = "direct solve not finite";
  return bad;
}

// the solution y of the scaled rows to every rank, as node pressures p
void FixHFRACFlow::gather_pressures(const std::vector<double> &y, const std::vector<double> &diag)
{
  const int nrow = iupper - ilower + 1;
  std::vector<double> mine(nrow);
  for (int r = 0; r < nrow; r++) mine[r] = y[r] / std::sqrt(diag[node_of_row[ilower + r]]);
  const auto all = allgatherv(mine, MPI_DOUBLE, world);    // in row order
  for (int r = 0; r < nrows; r++) p[node_of_row[r]] = all[r];
  for (int n = 0; n < nnodes; n++)
    if (!std::isfinite(p[n]))
      error->all(FLERR, "Fix hfrac/flow: pressure of node {} is {} at step {}", n, p[n],
                 update->ntimestep);
}

/* The residual of the unscaled system at p, in difference form:
     r_n = n A_n (p0_n - p_n) / dt + src_n - sum_t T_t (p_n - p_other)
   (src: injection and fracture storage). Formed as diag p - sum T p_j, it would lose
   eps x (the largest conductance) x |p| to cancellation; here each flux is the product of a
   conductance and a difference of pressures, accurate to its own size. */
void FixHFRACFlow::exact_residual(const std::vector<double> &T, const std::vector<double> &src,
                                  std::vector<double> &r, bool with_pins) const
{
  const double dt = dt_flow;
  for (int n = 0; n < nnodes; n++)
    r[n] = (storage0[n] * (p_start[n] - p[n]) + beta[n] * (p_used[n] - p[n]) +
            (with_pins ? pin[n] * (p_cav - p[n]) : 0.0)) /
            dt +
        src[n];
  for (int t = 0; t < nthroats; t++) {
    const Throat &th = throats[t];
    if (th.b == NOFLOW) continue;
    const double pb = th.b >= 0 ? p[th.b] : bnds[FIXED - th.b].value;
    const double flux = T[t] * (p[th.a] - pb);
    r[th.a] -= flux;
    if (th.b >= 0) r[th.b] += flux;
  }
}

/* ----------------------------------------------------------------------
   Fracture clusters (nodes joined by broken throats). A cluster whose internal conductance
   exceeds its links to the rest by a contrast C is a near-null mode of the matrix: its mean
   pressure is set only by its storage and its weak links, and a Krylov solve to a relative
   residual tol leaves it wrong by up to about tol x C (measured on the isolated case of
   examples/flow: 0.12 of the pressure range at C = 1e14, 1.5e-6 at 1e10). The correction is
   the Galerkin projection on the cluster indicators, E c = R, p += c on each cluster, with E
   the clusters' storage and links to the rest (their internal throats left out, not
   cancelled) and R the sums of the exact residual over each cluster. The caller (solve)
   alternates it with Krylov solves for the correction of the exact residual until both the
   residual and the cluster corrections are at the tolerance: iterative refinement, whose
   residual each Krylov solve reduces by tol, so that the error it leaves in the cluster
   means shrinks with it (measured: every pore within 1.1e-11 of a cancellation-free
   elimination at C up to 1e14, in at most 9 refinements). Returns the largest correction
   relative to the largest pressure (0: none applied). Every rank computes the same (p is
   replicated).
------------------------------------------------------------------------- */

double FixHFRACFlow::coarse_correction(const std::vector<double> &T, const std::vector<double> &r)
{
  // clusters by union-find over broken throats
  std::vector<int> parent(nnodes);
  for (int n = 0; n < nnodes; n++) parent[n] = n;
  auto root = [&](int n) {
    while (parent[n] != n) n = parent[n] = parent[parent[n]];
    return n;
  };
  bool any = false;
  for (int t = 0; t < nthroats; t++)
    if (broken[t] && throats[t].b >= 0) {
      parent[root(throats[t].a)] = root(throats[t].b);
      any = true;
    }
  if (!any) return 0.0;
  std::vector<int> cl(nnodes, -1), size(nnodes, 0);
  for (int n = 0; n < nnodes; n++) size[root(n)]++;
  int ncl = 0;
  for (int n = 0; n < nnodes; n++)
    if (size[root(n)] > 1 && cl[root(n)] < 0) cl[root(n)] = ncl++;
  for (int n = 0; n < nnodes; n++) cl[n] = size[root(n)] > 1 ? cl[root(n)] : -1;

  // The coarse vectors: each cluster's indicator, extended into its neighbourhood by SWEEPS
  // Jacobi sweeps of the homogeneous equation (smoothed aggregation): a cluster's mean moves its
  // neighbours with it, and the extension takes that tail out of the Krylov solve's hands.
  // Measured against no extension: 34 instead of 40 refinements on the isolated case of
  // examples/flow (at most 9 instead of 11 per solve), 18 instead of 24 in in.well on packing
  // seed 9 (unconverged continue), the same pressures to 1e-11.
  // They are nonzero on the clusters' nodes and SWEEPS throats around them only: the support,
  // in node order (at 10^6 pores with 35 cracks, vectors over every node took 60 ms a call, on
  // every rank; bench/README.md). z[k]: the (cluster, value) pairs of node sup[k].
  static constexpr int SWEEPS = 2;
  const double dt = dt_flow;
  std::vector<int> at(nnodes, -1), sup;
  for (int n = 0; n < nnodes; n++)
    if (cl[n] >= 0) at[n] = 0;
  for (int sweep = 0; sweep < SWEEPS; sweep++) {
    std::vector<int> grow;
    for (int n = 0; n < nnodes; n++)
      if (at[n] == sweep)
        for (int q = node_throat_ptr[n]; q < node_throat_ptr[n + 1]; q++) {
          const Throat &th = throats[node_throat[q]];
          const int o = th.a == n ? th.b : th.a;
          if (o >= 0 && at[o] < 0) grow.push_back(o);
        }
    for (int o : grow) at[o] = sweep + 1;
  }
  for (int n = 0; n < nnodes; n++)
    if (at[n] >= 0) {
      at[n] = sup.size();
      sup.push_back(n);
    }
  const int nsup = sup.size();
  std::vector<std::vector<std::pair<int, double>>> z(nsup);
  for (int k = 0; k < nsup; k++)
    if (cl[sup[k]] >= 0) z[k].emplace_back(cl[sup[k]], 1.0);
  for (int sweep = 0; sweep < SWEEPS; sweep++) {
    std::vector<std::vector<std::pair<int, double>>> next(nsup);
    for (int k = 0; k < nsup; k++) {
      const int n = sup[k];
      if (cl[n] >= 0) {
        next[k] = z[k];
        continue;
      }
      double d = (storage0[n] + beta[n] + pin[n]) / dt;
      std::vector<std::pair<int, double>> acc;
      for (int q = node_throat_ptr[n]; q < node_throat_ptr[n + 1]; q++) {
        const int t = node_throat[q];
        const Throat &th = throats[t];
        d += T[t];
        const int o = th.a == n ? th.b : th.a;
        if (o < 0 || at[o] < 0) continue;
        for (auto &kv : z[at[o]]) acc.emplace_back(kv.first, T[t] * kv.second);
      }
      // fixed-boundary throats of n are in node_throat too (b < 0): d includes them
      std::sort(acc.begin(), acc.end());
      for (size_t a = 0; a < acc.size();) {
        double v = 0.0;
        size_t b = a;
        for (; b < acc.size() && acc[b].first == acc[a].first; b++) v += acc[b].second;
        next[k].emplace_back(acc[a].first, v / d);
        a = b;
      }
    }
    z.swap(next);
  }
  // R_k = z_k . r (exact residual); E_kl = z_k . A z_l in difference form: sum over throats
  // of T dz_k dz_l plus the storage and fixed-boundary terms, so that the internal throats of a
  // cluster (where z is 1 at both ends) add exactly nothing
  std::vector<double> R(ncl, 0.0);
  std::vector<Eigen::Triplet<double>> E;
  for (int k = 0; k < nsup; k++) {
    const int n = sup[k];
    const double sn = (storage0[n] + beta[n] + pin[n]) / dt;
    for (auto &ka : z[k]) {
      R[ka.first] += ka.second * r[n];
      for (auto &kb : z[k]) E.emplace_back(ka.first, kb.first, sn * ka.second * kb.second);
    }
  }
  std::vector<std::pair<int, double>> dz;
  for (int t = 0; t < nthroats; t++) {
    const Throat &th = throats[t];
    if (th.b == NOFLOW) continue;
    const int ka = at[th.a], kb = th.b >= 0 ? at[th.b] : -1;
    if (ka < 0 && kb < 0) continue;
    dz.clear();
    if (ka >= 0)
      for (auto &kv : z[ka]) dz.push_back(kv);
    if (kb >= 0)
      for (auto &kv : z[kb]) dz.emplace_back(kv.first, -kv.second);
    if (dz.empty()) continue;
    std::sort(dz.begin(), dz.end());
    size_t m = 0;
    for (size_t a = 0; a < dz.size();) {    // merge: z_k(a) - z_k(b)
      double v = 0.0;
      size_t b = a;
      for (; b < dz.size() && dz[b].first == dz[a].first; b++) v += dz[b].second;
      if (v != 0.0) dz[m++] = {dz[a].first, v};
      a = b;
    }
    dz.resize(m);
    for (auto &ka : dz)
      for (auto &kb : dz) E.emplace_back(ka.first, kb.first, T[t] * ka.second * kb.second);
  }
  Eigen::SparseMatrix<double> Em(ncl, ncl);
  Em.setFromTriplets(E.begin(), E.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(Em);
  Eigen::VectorXd c = ldlt.solve(Eigen::Map<Eigen::VectorXd>(R.data(), ncl));
  if (ldlt.info() != Eigen::Success || !c.allFinite())
    error->all(FLERR, "Fix hfrac/flow: the fracture-cluster balance could not be solved");
  double pscale = 0.0;
  for (int n = 0; n < nnodes; n++) pscale = std::max(pscale, std::fabs(p[n]));
  pscale = std::max(pscale, fixed_pressure_max());
  double cmax = 0.0;
  for (int k = 0; k < nsup; k++)
    for (auto &kv : z[k]) {
      p[sup[k]] += kv.second * c[kv.first];
      cmax = std::max(cmax, std::fabs(kv.second * c[kv.first]));
    }
  return cmax / std::max(pscale, 1e-300);
}

/* ----------------------------------------------------------------------
   verify yes: the same system solved directly (Eigen, rank 0) and the condition number of the
   scaled matrix, for the stability tests
------------------------------------------------------------------------- */

void FixHFRACFlow::verify_direct(const std::vector<double> &diag, const std::vector<double> &rhs)
{
  double res[2] = {0.0, 0.0};
  if (comm->me == 0) {
    if (nnodes > VERIFY_MAX)
      error->one(FLERR, "Fix hfrac/flow verify is for systems of at most {} nodes", VERIFY_MAX);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nnodes, nnodes);
    for (int n = 0; n < nnodes; n++) A(n, n) = diag[n];
    for (int t = 0; t < nthroats; t++) {
      const Throat &th = throats[t];
      if (th.b < 0) continue;
      const double T = conductance(t);
      A(th.a, th.b) -= T;
      A(th.b, th.a) -= T;
    }
    Eigen::VectorXd bb = Eigen::Map<const Eigen::VectorXd>(rhs.data(), nnodes);
    Eigen::VectorXd s =
        Eigen::Map<const Eigen::VectorXd>(diag.data(), nnodes).cwiseSqrt().cwiseInverse();
    Eigen::MatrixXd As = s.asDiagonal() * A * s.asDiagonal();
    Eigen::VectorXd x = s.asDiagonal() * As.ldlt().solve(s.asDiagonal() * bb);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(As, Eigen::EigenvaluesOnly);
    res[1] = es.eigenvalues().maxCoeff() / es.eigenvalues().minCoeff();
    double emax = 0.0, xmax = 0.0;
    for (int n = 0; n < nnodes; n++) {
      emax = std::max(emax, std::fabs(x[n] - p[n]));
      xmax = std::max(xmax, std::fabs(x[n]));
    }
    res[0] = emax / std::max(xmax, 1e-300);
  }
  MPI_Bcast(res, 2, MPI_DOUBLE, 0, world);
  verify_err = res[0];
  verify_cond = res[1];
}

/* ---------------------------------------------------------------------- */

void FixHFRACFlow::post_force(int)
{
  if (atom->nmax > nmax_atom) {
    nmax_atom = atom->nmax;
    memory->destroy(peratom);
    memory->create(peratom, nmax_atom, 5, "hfrac/flow:peratom");
    array_atom = peratom;
  }
  if (following) solve_following();
  double **f = atom->f;
  const tagint ntag = sample_ptr.size() - 2;
  // The pressure at a disc, its gradient and its pressure force depend on the pressures alone
  // (their weights are the reference lattice's), and a relaxation evaluates the forces many
  // times under the same pressures: each disc's values are kept (by tag, computed when first
  // needed) until the pressures or boundary values change. Measured on examples/vertical_well
  // (high case, packing seed 1, 100 x 100, the two runs side by side): the same breaks and
  // pressures to the bit, the relaxation's time 26.8 s -> 24.3 s, the run's 46.7 s -> 45.1 s
  // (the coupling's Newton products, which apply other pressures, are the rest of these sums).
  std::vector<double> bv(bnds.size());
  for (size_t b = 0; b < bnds.size(); b++) bv[b] = bnds[b].value;
  // Where only node pressures changed, only the discs that read one of those nodes are
  // computed again (with matrix no, the nodes of the fractures): the same values. Measured on
  // the 200 x 200 vertical well: post_force and disc_force were 7 % of the run's samples.
  if (bv != cache_bnd || (tagint) cache_have.size() != ntag + 1 || cache_p.size() != p.size()) {
    cache_p = p;
    cache_bnd = bv;
    cache_have.assign(std::max<tagint>(ntag + 1, 0), 0);
    cache_val.resize(5 * cache_have.size());
  } else if (p != cache_p) {
    if (node_tag_ptr.size() != p.size() + 1) node_tags();
    for (size_t n = 0; n < p.size(); n++)
      if (!(p[n] == cache_p[n]))
        for (int k = node_tag_ptr[n]; k < node_tag_ptr[n + 1]; k++) cache_have[node_tag[k]] = 0;
    cache_p = p;
  }
  for (int i = 0; i < atom->nlocal; i++) {
    const tagint t = atom->tag[i];
    double *val = peratom[i];
    if (t <= ntag && cache_have[t]) {
      for (int c = 0; c < 5; c++) val[c] = cache_val[5 * t + c];
    } else {
      double g[3] = {0.0, 0.0, 0.0}, fp[2] = {0.0, 0.0};
      if (t <= ntag) {
        for (int k = sample_ptr[t]; k < sample_ptr[t + 1]; k++) {
          const double v = node_value(sample_node[k]);
          for (int c = 0; c < 3; c++) g[c] += sample_w[3 * k + c] * v;
        }
        if (forceflag) disc_force(t, nullptr, fp);
      }
      for (int c = 0; c < 3; c++) val[c] = g[c];
      val[3] = fp[0];
      val[4] = fp[1];
      if (t <= ntag) {
        for (int c = 0; c < 5; c++) cache_val[5 * t + c] = val[c];
        cache_have[t] = 1;
      }
    }
    // a disc that has lost all its bonds is a loose grain: the skeleton no longer carries a
    // seepage force on it, and a quasi-static relaxation would have no equilibrium for it
    if (forceflag && (atom->mask[i] & groupbit) && atom->nspecial[i][0] > 0) {
      f[i][0] += val[3];    // the force applied
      f[i][1] += val[4];
    } else
      val[3] = val[4] = 0.0;
  }
}

/* the discs (tags) whose gradient samples or pressure force read each node (post_force) */
void FixHFRACFlow::node_tags()
{
  const tagint ntag = sample_ptr.size() - 2;
  std::vector<int> count(p.size() + 1, 0);
  auto each = [&](auto f) {
    for (tagint t = 1; t <= ntag; t++) {
      for (int k = sample_ptr[t]; k < sample_ptr[t + 1]; k++)
        if (sample_node[k] >= 0) f(sample_node[k], t);
      if (t + 1 < (tagint) force_ptr.size())
        for (int k = force_ptr[t]; k < force_ptr[t + 1]; k++)
          if (force_node[k] >= 0) f(force_node[k], t);
    }
  };
  each([&](int n, tagint) {
    count[n + 1]++;
  });
  for (size_t n = 0; n < p.size(); n++) count[n + 1] += count[n];
  node_tag_ptr = count;
  node_tag.resize(count.back());
  each([&](int n, tagint t) {
    node_tag[count[n]++] = t;
  });
}

void FixHFRACFlow::post_run()
{
  // the state a run ends in, when it was not dumped: a run stopped early (fix halt), one of at
  // least N steps (not each of a loop of short runs), or a run 0 (which asks for the present
  // state: the Python driver of examples/vertical_well ends its loop of run 1 with one)
  if (dump_every && built && update->ntimestep > 0 && update->ntimestep != last_dump &&
      (update->ntimestep < update->laststep ||
       update->ntimestep - update->firststep >= dump_every ||
       update->laststep == update->firststep))
    write_dump();
  double setup = solver ? solver->setup_time : 0.0, solve = solver ? solver->solve_time : 0.0;
  if (comm->me == 0)
    utils::logmesg(lmp,
                   "fix hfrac/flow: {} solves, {} AMG setups, {} refinement solves, {} solves "
                   "retried with a new setup, {} solved directly, {} solves left short of tol "
                   "(worst residual {:.3g}) in all; in this run {} coupling solves (at most {} "
                   "in one sequence, {} GMRES iterations in Newton steps, {} steps cut to the "
                   "trust region, {} replaced by the fixed point, {} damped, {} step cuts); "
                   "this run's wall time in assembly {:.3f} s, AMG setup {:.3f} s, Krylov "
                   "solve {:.3f} s, direct solve {:.3f} s, gather and volumes {:.3f} s\n",
                   nsolve, nsetup, nrefine, nretry, ndirect, nshort, worst_short, ncouple,
                   couple_most, newton_krylov, newton_cut, newton_fixed, ndamped, ncuts,
                   time_assemble, setup, solve, time_direct, time_gather);
  if (cavitation && comm->me == 0) {
    int npin = 0;
    double vol = 0.0;
    for (int n = 0; n < nnodes; n++) {
      npin += pin[n] > 0.0;
      vol += lag[n];
    }
    utils::logmesg(lmp,
                   "fix hfrac/flow: cavitation: {} nodes at the floor {:.6g}, void (fluid lag) "
                   "{:.6g} of fracture storage {:.6g}; {} candidates of the floor in Newton "
                   "steps; at most {} solves of a set of nodes at the floor; {} kept at the "
                   "floor after cycling (void down to {:.3g} of their fluid)\n",
                   npin, p_cav, vol, tot.fracture + vol, newton_floor, cav_most, cav_kept,
                   cav_kept_void);
  }
  if (monolithic != MONO_NO && comm->me == 0)
    utils::logmesg(lmp,
                   "fix hfrac/flow: monolithic {}: {} steps relaxed with the pressures "
                   "following the geometry, {} flow solves in their force evaluations, {} "
                   "coupled Newton steps, {} relaxations that stopped above tol and were "
                   "relaxed again under fixed pressures\n",
                   monolithic == MONO_ALWAYS ? "yes" : "rescue", nfollow_steps, nfollow_solves,
                   nfollow_newton, nfollow_stopped);
  nfollow_steps = nfollow_solves = nfollow_newton = nfollow_stopped = 0;
  if (loose_open && comm->me == 0)
    utils::logmesg(lmp,
                   "fix hfrac/flow: loose open: {} broken throats at discs of loose pieces "
                   "conduct at the smaller disc's radius\n",
                   nloose_open);
  ncouple = 0;
  couple_most = 0;
  newton_krylov = 0;
  newton_cut = 0;
  newton_fixed = 0;
  newton_floor = 0;
  cav_kept = 0;
  cav_kept_void = 0.0;
  cav_most = 0;
  ndamped = 0;
  ncuts = 0;
}

double FixHFRACFlow::compute_vector(int n)
{
  switch (n) {
    case 0:
      return time;
    case 1:
      for (auto &b : bnds)
        if (!b.fixed) return b.pressure;
      return sources.empty() ? 0.0 : p[sources[0].node];
    case 2:
      return tot.injected;
    case 3:
      return tot.matrix;
    case 4:
      return tot.fracture;
    case 5:
      return tot.outflow;
    case 6:
      return step_error;
    case 7:
      return last_iter;
    case 8:
      return last_relres;
    case 9:
      return std::count(broken.begin(), broken.end(), 1);
    case 10:
      return nsetup;
    case 11:
      return verify_err;
    case 12:
      return verify_cond;
    case 13:
      return step_couple;
    case 14:
      return geo_error;
    case 15:
    case 16:
    case 17:
    case 18:
    case 19:
    case 20:
    case 21:
    case 22:
    case 23:
    case 24:
    case 25:
      // one search per change of the broken throats (a thermo line asks for several values)
      if (reach_version != broken_version) {
        fracture_reach(reach_cache);
        reach_version = broken_version;
      }
      return reach_cache[n - 15];
    default: {
      const int k = (n - NVECTOR) / 2;
      return (n - NVECTOR) % 2 ? bnds[k].flow : bnds[k].pressure;
    }
  }
}

/* ----------------------------------------------------------------------
   The fracture joined to the injection node (that of compute_vector's pressure: the first rate
   boundary, else the first source's pore) through broken throats: their count, the bounding
   box of their bonds' midpoints (xlo xhi ylo yhi) and the largest distance of a midpoint from
   the injection point (the source's point, or the mean of the rate boundary's wall midpoints);
   then the count and the bounding box of the other broken throats (microcracks, beams broken in
   compression away from the fractures). A bounding box is 0 while it holds no throat. broken
   is the same on every rank.
------------------------------------------------------------------------- */

void FixHFRACFlow::fracture_reach(double *out) const
{
  for (int k = 0; k < 11; k++) out[k] = 0.0;
  if (!built) return;
  int start = -1;
  for (auto &b : bnds)
    if (!b.fixed) {
      start = b.node;
      break;
    }
  if (start < 0 && !sources.empty()) start = sources[0].node;
  std::vector<char> counted(nthroats, 0);
  double x0 = 0.0, y0 = 0.0;
  if (start >= 0) {
    if (start < npores) {
      x0 = sources[0].x;
      y0 = sources[0].y;
    } else {
      int nwall = 0;
      for (int q = node_throat_ptr[start]; q < node_throat_ptr[start + 1]; q++) {
        x0 += throats[node_throat[q]].mx;
        y0 += throats[node_throat[q]].my;
        nwall++;
      }
      if (nwall) x0 /= nwall, y0 /= nwall;
    }
    std::vector<char> seen(nnodes, 0);
    std::vector<int> stack = {start};
    seen[start] = 1;
    while (!stack.empty()) {
      const int n = stack.back();
      stack.pop_back();
      for (int q = node_throat_ptr[n]; q < node_throat_ptr[n + 1]; q++) {
        const int t = node_throat[q];
        if (!broken[t] || counted[t]) continue;
        counted[t] = 1;
        const int other = (throats[t].a == n) ? throats[t].b : throats[t].a;
        if (other >= 0 && !seen[other]) {
          seen[other] = 1;
          stack.push_back(other);
        }
      }
    }
  }
  // the bounding boxes: out[1..4] of the joined throats, out[7..10] of the others
  double box[2][4] = {{INFINITY, -INFINITY, INFINITY, -INFINITY},
                      {INFINITY, -INFINITY, INFINITY, -INFINITY}};
  int count[2] = {0, 0};
  double far = 0.0;
  for (int t = 0; t < nthroats; t++) {
    if (!broken[t]) continue;
    const Throat &th = throats[t];
    const int k = counted[t] ? 0 : 1;
    count[k]++;
    box[k][0] = std::min(box[k][0], th.mx);
    box[k][1] = std::max(box[k][1], th.mx);
    box[k][2] = std::min(box[k][2], th.my);
    box[k][3] = std::max(box[k][3], th.my);
    if (!k) far = std::max(far, std::hypot(th.mx - x0, th.my - y0));
  }
  out[0] = count[0];
  out[5] = far;
  out[6] = count[1];
  for (int k = 0; k < 2; k++)
    if (count[k])
      for (int j = 0; j < 4; j++) out[k ? 7 + j : 1 + j] = box[k][j];
}

/* ---------------------------------------------------------------------- */

void FixHFRACFlow::write_dump()
{
  last_dump = update->ntimestep;
  if (comm->me != 0) return;
  auto name = fmt::format("{}.{}.pores", dump_prefix, update->ntimestep);
  FILE *fp = fopen(name.c_str(), "w");
  if (!fp)
    error->one(FLERR, "Cannot open fix hfrac/flow dump file {}: {}", name, utils::getsyserror());
  fmt::print(fp, "# step {} time {:.10g}\n# x y p area\n", update->ntimestep, time);
  for (int k = 0; k < npores; k++)
    fmt::print(fp, "{:.8g} {:.8g} {:.17g} {:.17g}\n", pore_cx[k], pore_cy[k], p[k], pore_area[k]);
  fclose(fp);
  name = fmt::format("{}.{}.throats", dump_prefix, update->ntimestep);
  fp = fopen(name.c_str(), "w");
  if (!fp)
    error->one(FLERR, "Cannot open fix hfrac/flow dump file {}: {}", name, utils::getsyserror());
  fmt::print(fp, "# step {} time {:.10g}\n# tag1 tag2 pore1 pore2 broken aperture conductance\n",
             update->ntimestep, time);
  for (int t = 0; t < nthroats; t++)
    fmt::print(fp, "{} {} {} {} {} {:.17g} {:.17g}\n", throats[t].ti, throats[t].tj, throats[t].a,
               throats[t].b, (int) broken[t], aperture[t], conductance(t));
  fclose(fp);
}

/* ----------------------------------------------------------------------
   restart: the pores, the pressures and the running totals
------------------------------------------------------------------------- */

void FixHFRACFlow::write_restart(FILE *fp)
{
  if (comm->me != 0) return;
  std::vector<double> buf = {(double) npores, (double) nnodes, time,         tot.injected,
                             tot.outflow,     tot.matrix,      tot.fracture, (double) nsolve};
  for (auto &t : pore_atoms)
    for (tagint a : t) buf.push_back((double) a);
  buf.insert(buf.end(), p.begin(), p.end());
  int bytes = buf.size() * sizeof(double);
  fwrite(&bytes, sizeof(int), 1, fp);
  fwrite(buf.data(), sizeof(double), buf.size(), fp);
}

void FixHFRACFlow::restart(char *buf)
{
  auto *d = (double *) buf;
  const int np = (int) d[0], nn = (int) d[1];
  time = time_start = d[2];
  tot = {d[3], d[4], d[5], d[6]};
  tot_start = tot;
  nsolve = (int) d[7];
  pore_atoms.resize(np);
  int k = 8;
  for (auto &t : pore_atoms)
    for (tagint &a : t) a = (tagint) d[k++];
  p.assign(d + k, d + k + nn);
}

double FixHFRACFlow::memory_usage()
{
  double bytes = (double) npores * (3 * sizeof(tagint) + 3 * sizeof(double));
  bytes +=
      (double) nthroats * (sizeof(Throat) + sizeof(char) + 2 * sizeof(double) + 2 * sizeof(int));
  bytes += (double) nnodes * 8 * sizeof(double);
  bytes += (double) sample_node.size() * (sizeof(int) + 3 * sizeof(double));
  bytes += (double) nmax_atom * 5 * sizeof(double);
  return bytes;
}
