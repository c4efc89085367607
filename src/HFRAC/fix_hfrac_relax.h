/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: quasi-static relaxation of the disc network (positions and rotations)
   to mechanical equilibrium, and the one-beam-at-a-time breaking loop of
   Huang, Mattson and Podgornay (section 2.1).
------------------------------------------------------------------------- */

#ifdef FIX_CLASS
// clang-format off
FixStyle(hfrac/relax,FixHFRACRelax);
// clang-format on
#else

#ifndef LMP_FIX_HFRAC_RELAX_H
#define LMP_FIX_HFRAC_RELAX_H

#include "fix.h"
#include "hfrac_listener.h"

#include <vector>

namespace LAMMPS_NS {
namespace HFRAC_NS {
  class NewtonSolver;
}

class FixHFRACRelax : public Fix, public HFRAC_NS::Relaxer {
 public:
  FixHFRACRelax(class LAMMPS *, int, char **);
  ~FixHFRACRelax() override;
  int setmask() override;
  void init() override;
  void setup(int) override;
  void post_force(int) override;
  double compute_scalar() override;
  double compute_vector(int) override;
  void write_restart(FILE *) override;
  void restart(char *) override;
  void post_run() override;
  void post_constructor() override;

  // relax; then remove the most overloaded beam and relax again until no beam exceeds eq. 3
  // (at most maxbreak removals; relaxed: the first relaxation was done already); returns the
  // number of beams removed
  int relax_and_break(int vflag, bool relaxed = false);
  // relax to the tolerance; returns the iterations used
  int relax();
  // forces and torques of the present state (final: the evaluation left for output, see the
  // .cpp); the energies are left in the styles for LAMMPS's output, not reduced here
  void energy_force(int vflag, bool final = false);
  bool linear_response(const std::vector<double> &f, std::vector<double> &du,
                       const std::vector<tagint> *need = nullptr) override;
  bool is_loose(tagint tag) const override
  {
    return tag >= 0 && tag < (tagint) loose.size() && loose[tag];
  }

 protected:
  enum { NEWTON, FIRE, CG };
  int method, breakflag, maxiter, maxbreak, setupflag, refactor_iters, predictflag, rewindflag;
  double tol, dtmax;
  char *logname;
  FILE *logfp;
  // halt: an equal-style variable tested after each removal's relaxation; nonzero ends this
  // timestep's removals (output [11] then 1)
  char *halt_name;
  int halt_var;
  bool halted;

  class BondHFRACBeam *beam;
  class PairHFRACContact *contact;
  HFRAC_NS::NewtonSolver *solver;    // the Newton linear algebra (rank 0; hfrac_newton.h)

  bool reneighbor_next;
  double fscale, lscale;            // typical breaking force and bond length: residual scales
  std::vector<int> mobile_index;    // tag -> mobile atom number, -1 if held (Newton only)
  int nmobile;
  std::vector<double> lbuf, gbuf;    // communication buffers

  // load-step predictor: per atom the state at the end of the last step and the increment of
  // that step (x, y, theta each), kept by an internal fix STORE/ATOM
  class FixStoreAtom *store;
  char *id_store;
  bool have_prev, have_incr;
  bigint natoms_prev;
  void predict();
  void remember(bool increment_valid);

  // rewind: a load step that overloads a beam is cut back to the load at which the first beam
  // reaches eq. 3's limit; its beams break in the next timestep, at that load
  bool pending;          // this timestep breaks at the last one's load
  double end_tau;        // largest tau at the end of the last timestep (> 1: unknown)
  double last_tau;       // largest tau found by the last call of worst_beam()
  double step_lambda;    // fraction of this timestep's load increment applied
  double worst_beam(int64_t &key);
  void rewind_load(double tau1);
  void set_state(double lambda);
  void finish_step(int vflag);

  // statistics: per step and in total
  bigint nbroken;
  int step_breaks, step_relax, step_iter, step_linear, step_factor, last_iter;
  int step_couple;    // relaxations again after a listener changed its loads (coupling)
  double last_residual;
  int worst_tag;    // atom with the largest residual
  enum { T_FORCE, T_ASSEMBLE, T_SOLVE, T_UPDATE, T_REBREAK, NTIMING };
  double timing[NTIMING];           // wall time by part, printed after each run
  bigint ntiming[NTIMING];          // and how often each part ran
  bigint run_linear, run_factor;    // CG iterations and factorisations in the run

  // Loose pieces: connected components of the beam graph with no disc outside the group. They
  // have no stiffness of their own against rigid motion, so no equilibrium; they are held
  // where they are (see the .cpp). The graph is replicated by tag on every rank.
  std::vector<std::vector<tagint>> beam_adj;    // tag -> bonded tags
  std::vector<char> held_tag, loose;            // by tag: outside the group; in a loose piece
  bool loose_free;                              // loose free: loose pieces without contacts
  bigint nloose;                                // discs in loose pieces now
  bool graph_built;
  void find_loose();
  double tether;                 // loose tether K (0: loose pieces are held)
  std::vector<double> anchor;    // by tag: x, y, theta where it came loose, and a set flag
  double tether_forces();
  // springs of other fixes (HFRAC_NS::SpringSource: fix hfrac/confine surround), merged by tag
  // (4 per tag: k, x, y, theta; several on one disc act as one of their summed stiffness at the
  // stiffness-weighted anchor, the same forces)
  std::vector<double> spring;
  std::vector<int> spring_versions;    // of the sources, when spring was merged
  bool spring_assemble;                // the Newton matrix lacks the present springs
  void update_springs();
  double spring_forces();
  double spring_to(int i, double k, const double *at);    // one disc's spring; its energy
  void graph_remove(tagint lo, tagint hi);
  void loose_changed();
  inline bool mobile(int i) const;    // in the group and not loose

  double residual();
  void check_bounds();
  double largest_rotation();
  void rotate(int i, double dtheta);
  int relax_newton();
  HFRAC_NS::GeometryLoad *load = nullptr;    // a load that follows the geometry, or null
  bool coupled_step(std::vector<double> &duvec);
  std::vector<int> mirror_tags(tagint n);
  int line_search(const std::vector<double> &du, double &resid, int nhalf, int &assemble,
                  bool energy = false);
  double e_int;                 // this rank's beam and contact energy at the last evaluation
  std::vector<double> fint;     // and its internal forces and torques (x, y, z per local atom)
  bool stalled;                 // the last relaxation found no step that lowers the residual
  bigint ndamped;               // damped (Levenberg-Marquardt) Newton steps in this run
  bigint nflipped;              // steps of the factor with its negative pivots made positive
  bigint ncreeping;             // iterations that took the damped steps first after creeping steps
  bigint nstale;                // steps of an earlier matrix that found no decrease: assembled anew
  double norm2;                 // sum of squares of the scaled residual, set by residual()
  int unconverged_error;        // a relaxation above tol stops the run (else: warning, no breaks)
  bool unbalanced;              // the last relaxation ended above tol
  bigint nunbalanced;           // such relaxations in this run (unconverged continue)
  int sym_groupbit, sym_dir;    // symmetry: discs on a mirror line with normal x (0) or y (1)
  int relax_fire();
  int relax_cg();
  void build_mobile_index();
  bool break_worst();
  void assemble_local(std::vector<double> &elems);
};

}    // namespace LAMMPS_NS

#endif
#endif
