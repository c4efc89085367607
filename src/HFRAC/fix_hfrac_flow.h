/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: fluid flow on the lattice conjugate to the disc network (a pore per bond
   triangle, a throat across each bond), matrix diffusion and cubic-law flow in broken
   bonds, solved by backward Euler with hypre, and the pressure-gradient force on the
   discs (Huang, Mattson and Podgornay, section 2.2, eqs. 4-12).
------------------------------------------------------------------------- */

#ifdef FIX_CLASS
// clang-format off
FixStyle(hfrac/flow,FixHFRACFlow);
// clang-format on
#else

#ifndef LMP_FIX_HFRAC_FLOW_H
#define LMP_FIX_HFRAC_FLOW_H

#include "fix.h"
#include "hfrac_listener.h"

#include <array>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace LAMMPS_NS {
namespace HFRAC_NS {
  class LinearSolver;
}

class FixHFRACFlow : public Fix, public HFRAC_NS::RelaxListener, public HFRAC_NS::GeometryLoad {
 public:
  FixHFRACFlow(class LAMMPS *, int, char **);
  ~FixHFRACFlow() override;
  int setmask() override;
  void init() override;
  void setup(int) override;
  void pre_force(int) override;
  void post_force(int) override;
  double compute_vector(int) override;
  void write_restart(FILE *) override;
  void restart(char *) override;
  double memory_usage() override;
  void beam_removed(tagint lo, tagint hi) override;
  bool relaxed(int k) override;
  bool follows() const override { return following; }
  bool step_force(const std::vector<double> &du0, std::vector<double> &df) override;
  void stop_following() override
  {
    following = false;
    nfollow_stopped++;
  }
  void end_of_step() override;
  void post_run() override;

 protected:
  // keywords
  double lambda, porosity, kmatrix, bres, fstore, p_init, tol;
  int maxiter, method, resolve, reuse, forceflag, cellforce, verify, dump_every;
  bigint last_dump;     // the step of the last dump
  int matrixflow;       // matrix no: no flow through intact rock, the system over the fractures'
                        // nodes only (the active ones: see partition)
  double couple_tol;    // coupling with fix hfrac/relax: pressure and aperture change (0: off)
  int couple_max;       // at most this many solves after relaxations per sequence
  std::string pores_file, dump_prefix;

  struct Boundary {    // boundary edges inside a region, joined to one node
    std::string region;
    bool fixed;    // fixed pressure, else injection at a rate
    double value;
    int node;       // unknown (rate) or -1
    double flow;    // present flow rate into the rock
    double pressure;
    double store;    // rate boundary: storage of the node (the wellbore's fluid)
    bool has_p0;     // and its initial pressure given (start)
  };
  struct Source {    // injection at a rate into the pore nearest a point
    double x, y, rate;
    int node;
  };
  std::vector<Boundary> bnds;
  std::vector<Source> sources;

  // the lattice, the same on every rank (built once; see the .cpp)
  bool built;
  int npores, nnodes, nthroats;
  std::vector<std::array<tagint, 3>> pore_atoms;
  std::vector<double> pore_area, pore_cx, pore_cy;
  struct Throat {
    int a, b;                 // nodes; b < 0: NOFLOW, or FIXED - k for fixed-pressure boundary k
    tagint ti, tj;            // the bond it crosses
    double width, len, tm;    // bond length, node distance, matrix conductance
    double dual;              // unfloored node distance: the dual (Voronoi) edge's length
    double mx, my;            // the bond's midpoint (the lattice's geometry)
  };
  std::vector<Throat> throats;
  std::vector<int> node_throat_ptr, node_throat;    // throats of each node
  std::vector<char> broken;
  std::vector<double> aperture;
  // loose open: a broken throat at a disc of a loose piece conducts as if its aperture were
  // at least the smaller disc's radius (per throat, 0 where not); the volume stays geometric
  bool loose_open = false;
  std::vector<double> b_loose;
  int nloose_open = 0;    // such throats at the last update
  // gradient samples per atom (by tag): node (or FIXED - k) and weights for p, dp/dx, dp/dy
  std::vector<int> sample_ptr, sample_node;
  std::vector<double> sample_w;
  // the pressure force on each atom (by tag) as a linear map of node values: node (or FIXED -
  // k) and the two force weights; eq. 10 from the gradient samples, or the dual cell (force cell)
  std::vector<int> force_ptr, force_node;
  std::vector<double> force_w;

  // state
  std::vector<double> p, p_start, vf, vf_start;    // node pressures, fracture volume per node
  std::vector<double> storage0;                    // n * area per node
  // cavitation (see the .cpp): the floor, whether it is on, per node the pin coefficient of a
  // node held at the floor (0: free) and the void (fluid lag) volume, in storage units, now
  // and at the start of the step
  bool cavitation;
  double p_cav;
  std::vector<double> pin, lag, lag_start;
  int cav_rounds;                // active-set rounds of the last solve
  std::vector<int> cav_flips;    // changes of each node's state in the last solve's rounds
  int cav_touched;               // nodes pinned at some point of the last solve's rounds
  int cav_most;                  // most rounds of one solve in this run
  bigint cav_kept;               // nodes kept at the floor after cycling, in this run
  double cav_kept_void;          // the most negative void of such a node, of its fluid
  int cavitation_update(const std::vector<double> &tdiag);
  void floor_pressures();
  // Coupling (see the .cpp): per node the fracture compliance beta = dV/dp (secant), the
  // pressures the present geometry is in equilibrium with, the fracture volume the solve
  // accounts for (vf + beta (p - p_used)), and the last solve's volumes and p_used
  std::vector<double> beta, p_used, vf_acc, vf_last, p_used_last;
  bool secant_known = false;    // a secant of beta computed in this run (compliance_floor)
  bigint first_step = -1;       // the timestep of the fix's first step (compliance_floor)
  bool secant_ok, last_solve_relaxed, couple_done;
  int couple_newton;             // Newton steps (else the plain fixed point)
  std::string mirror_group;      // mirror: discs on the line of a half-domain scene
  int mirror_dir, mirror_bit;    // its normal (0 x, 1 y) and the group's bit
  void disc_force(tagint t, const std::vector<double> *v, double *f) const;
  std::vector<double> diag_last;    // the diagonal of the last solve's matrix
  std::vector<double> open_dir;     // per throat: opening direction (0 0: closed)
  bigint newton_krylov;             // GMRES iterations of the Newton steps in this run
  bigint newton_cut;                // Newton steps cut to the trust region in this run
  bigint newton_floor;              // candidates of the floor in Newton steps
  bigint newton_fixed;              // and replaced by the plain fixed point
  void newton_step(const std::vector<double> &x);
  // the pieces of the coupling's linearisation (newton_step, step_force)
  void apply_inverse(const std::vector<double> &w, std::vector<double> &out);
  void response_discs(std::vector<tagint> &need, std::vector<int> &loaded) const;
  void change_force(const std::vector<int> &loaded, const std::vector<double> &v,
                    std::vector<double> &f) const;
  void residual_change(const std::vector<double> &du, double dt, std::vector<double> &dr) const;
  bool newton_product(HFRAC_NS::Relaxer *relaxer, const std::vector<tagint> &need,
                      const std::vector<int> &loaded, bool with_beta, const std::vector<double> &v,
                      std::vector<double> &out);
  bool gmres(const std::function<bool(const std::vector<double> &, std::vector<double> &)> &op,
             const std::vector<double> &rhs, std::vector<double> &d);
  // monolithic (keyword): the relaxations of a step follow the pressures, each force
  // evaluation with the flow solved at the present geometry (GeometryLoad): NO, RESCUE (from
  // a sequence that reached its maxiter on, for the rest of the step) or ALWAYS
  enum { MONO_NO, MONO_RESCUE, MONO_ALWAYS };
  int monolithic = MONO_RESCUE;
  bool following = false;           // in this step
  bool rescued = false;             // monolithic rescue: taken in this step
  bool following_solved = false;    // the last solve was at follow_b, follow_dir
  bool follow_solve = false;        // solve() is called by solve_following
  std::vector<double> follow_b, follow_dir;
  bigint nfollow_steps = 0, nfollow_solves = 0, nfollow_newton = 0;    // in this run
  bigint nfollow_stopped = 0;    // relaxations that stopped above tol following, in this run
  void solve_following();
  // backtracking of the coupling iteration: merit of the last solve's entry state, the last
  // accepted state and its merit, the step from it and the fraction of it now tried
  double entry_merit = 0.0, acc_merit = 0.0, back_lambda = 1.0;
  bool acc_valid = false;
  int nback = 0;
  std::vector<double> acc_x, trial_step, seq_x0;
  // damping of a stalled sequence (relaxed): of the next solve, its reference, the last merit
  double damp = 0.0, damp_ref = 0.0, damp_merit = 0.0, damp_start = 0.0, damp_check = 0.0;
  bool damp_phase = false;    // in a damped phase
  int damp_count = 0;         // its damped solves
  bool damping = false;       // solve() is called by relaxed
  bigint ndamped = 0;         // damped coupling solves in this run
  // step cutting (relaxed): the flow's present sub-step, the sub-steps' length in this step,
  // the end of the step, the solve count at which the present sequence began, the cuts of
  // this step and of the run
  double dt_flow = 0.0, dt_cut = 0.0, t_end = 0.0;
  int seq_k0 = 0, step_cuts = 0;
  std::vector<double> p_step, vf_step, lag_step;    // the state at the start of the step
  void start_here();
  bigint ncuts = 0;
  void couple_error(int k, double dp, double db);
  // per broken throat, over the present sequence: how often its aperture changed the most
  // between two solves, and the smallest and largest aperture it had then (couple_error)
  std::map<int, std::array<double, 3>> seq_swing;
  int step_couple;     // coupling solves in this step
  bigint ncouple;      // and in the run
  int couple_most;     // most in one sequence in this run
  double vg_end;       // fracture volume of the geometry at the end of the last step
  double geo_error;    // last step's balance with that geometric volume (see end_of_step)
  double time, time_start;
  double verify_err, verify_cond;    // verify yes: difference to a direct solve, condition
  bool have_vf;                      // fracture volumes of the present state known
  struct Totals {
    double injected, outflow, matrix, fracture;
  } tot, tot_start, tot_step;    // the run's, at the start of the sub-step, of the step
  double step_error, last_relres;
  int last_iter, krylov_iter, nsetup, changed_since_setup, setup_iter, nsolve;
  bool step_open;
  bool suction_warned;    // the warning of check_suction, once
  double dt_setup;
  double time_assemble, time_gather;    // wall time in this run

  // parallel layout: each rank owns the pores of its atoms, as contiguous hypre rows
  std::vector<int> row_of_node, node_of_row;    // row_of_node -1: not in the system
  int nrows;                                    // rows of the system (all ranks)
  bool all_active() const;
  int ilower, iupper;
  std::unique_ptr<HFRAC_NS::LinearSolver> solver;

  int nmax_atom;
  double **peratom;    // pressure at the disc and its gradient
  // per disc (by tag) the pressure, its gradient and the pressure force of the pressures in
  // cache_p and boundary values in cache_bnd (post_force)
  std::vector<double> cache_p, cache_bnd, cache_val;
  std::vector<char> cache_have;
  // per node the tags of the discs whose samples or force read it (node_tags)
  std::vector<int> node_tag_ptr;
  std::vector<tagint> node_tag;
  void node_tags();

  void fracture_reach(double *out) const;
  // fracture_reach's values, searched at broken_version (counts the changes of broken)
  double reach_cache[11] = {};
  bigint broken_version = 0, reach_version = -1;
  void build_lattice();
  void check_pores_against_bonds();
  void make_throats();
  void gradient_samples();
  void force_samples(const std::vector<char> &on_mirror);
  void partition();
  void update_broken_from_bonds();
  void update_apertures();
  void solve();
  void gather_pressures(const std::vector<double> &y, const std::vector<double> &diag);
  void scaled_rows(int lo, int hi, const std::vector<double> &T, const std::vector<double> &diag,
                   std::vector<int> &rowptr, std::vector<int> &cols,
                   std::vector<double> &vals) const;
  // the direct fallback of a failed iterative solve, valid for the matrix of the last assembly
  struct DirectFactor;
  std::unique_ptr<DirectFactor> direct;
  bool factor_direct(const std::vector<double> &T, const std::vector<double> &diag);
  int solve_scaled(const std::vector<double> &b, std::vector<double> &x, int &iterations,
                   double &relres, std::string &message);
  bigint ndirect = 0;          // solves that fell back to the direct one, in all
  double time_direct = 0.0;    // wall time in them
  void account();
  void compliance_floor();
  double coarse_correction(const std::vector<double> &T, const std::vector<double> &r);
  void exact_residual(const std::vector<double> &T, const std::vector<double> &src,
                      std::vector<double> &r, bool with_pins = true) const;
  int refine_rounds, nretry;    // refinements in the last solve; solves retried in all
  bigint nrefine;               // refinement solves in all
  bigint nshort;                // solves left above tol after MAX_REFINE refinements
  double worst_short;           // the largest relative residual they were left at
  void verify_direct(const std::vector<double> &diag, const std::vector<double> &rhs);
  void fracture_volumes();
  double conductance(int t) const;
  double node_value(int node) const;
  void write_dump();
  void check_suction();
  double fixed_pressure_max() const;
};

}    // namespace LAMMPS_NS

#endif
#endif
