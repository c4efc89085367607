/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: the linear solver of the flow lattice, behind an interface free of hypre
   types, so that the package builds without hypre (fix hfrac/flow then stops with an
   error at its creation).
------------------------------------------------------------------------- */

#ifndef LMP_HFRAC_LINEAR_H
#define LMP_HFRAC_LINEAR_H

#include <mpi.h>
#include <string>
#include <vector>

namespace LAMMPS_NS {
namespace HFRAC_NS {

  // A symmetric positive definite system distributed by contiguous row ranges: each rank
  // passes its rows ilower..iupper in CSR form with global column indices.
  class LinearSolver {
   public:
    enum { PCG, GMRES };
    virtual ~LinearSolver() = default;
    // new values in the same sparsity pattern; setup = rebuild the preconditioner, otherwise
    // the old one (from an earlier matrix) is reused
    virtual void set_matrix(const std::vector<int> &rowptr, const std::vector<int> &cols,
                            const std::vector<double> &vals, bool setup) = 0;
    // solves for x (in: the initial guess); returns 0 on success, else fills message
    virtual int solve(const std::vector<double> &rhs, std::vector<double> &x, int &iterations,
                      double &relres, std::string &message) = 0;
    double setup_time = 0.0, solve_time = 0.0;    // wall time in preconditioner setups, solves
  };

  // false when HFRAC was built without hypre; make_linear_solver() then returns nullptr
  bool have_linear_solver();
  LinearSolver *make_linear_solver(MPI_Comm comm, int ilower, int iupper, int method, double tol,
                                   int maxiter);

}    // namespace HFRAC_NS
}    // namespace LAMMPS_NS

#endif
