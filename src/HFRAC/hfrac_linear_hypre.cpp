/* ----------------------------------------------------------------------
   HFRAC: hypre IJ matrix on LAMMPS's communicator, solved by PCG or GMRES with a
   BoomerAMG V-cycle as preconditioner. Compiled only when hypre is found.
------------------------------------------------------------------------- */

#include "hfrac_linear.h"

#include <HYPRE.h>
#include <HYPRE_krylov.h>
#include <HYPRE_parcsr_ls.h>

#include <cmath>

using namespace LAMMPS_NS::HFRAC_NS;

namespace {

class HypreSolver : public LinearSolver {
 public:
  HypreSolver(MPI_Comm comm_, int ilo, int ihi, int method_, double tol_, int maxiter_) :
      comm(comm_), ilower(ilo), iupper(ihi), method(method_), tol(tol_), maxiter(maxiter_)
  {
    static bool initialised = false;
    if (!initialised) {
      HYPRE_Init();
      initialised = true;
    }
    HYPRE_IJMatrixCreate(comm, ilower, iupper, ilower, iupper, &A);
    HYPRE_IJMatrixSetObjectType(A, HYPRE_PARCSR);
    HYPRE_IJVectorCreate(comm, ilower, iupper, &b);
    HYPRE_IJVectorSetObjectType(b, HYPRE_PARCSR);
    HYPRE_IJVectorCreate(comm, ilower, iupper, &x);
    HYPRE_IJVectorSetObjectType(x, HYPRE_PARCSR);
  }

  ~HypreSolver() override
  {
    free_solver();
    HYPRE_IJMatrixDestroy(A);
    HYPRE_IJVectorDestroy(b);
    HYPRE_IJVectorDestroy(x);
  }

  void set_matrix(const std::vector<int> &rowptr, const std::vector<int> &cols,
                  const std::vector<double> &vals, bool setup) override
  {
    const int n = iupper - ilower + 1;
    if (!assembled) {
      std::vector<HYPRE_Int> sizes(n);
      for (int r = 0; r < n; r++) sizes[r] = rowptr[r + 1] - rowptr[r];
      HYPRE_IJMatrixSetRowSizes(A, sizes.data());
    }
    // an assembled IJ matrix is re-initialised and its existing entries overwritten
    HYPRE_IJMatrixInitialize(A);
    std::vector<HYPRE_Int> ncols(n), rows(n);
    for (int r = 0; r < n; r++) {
      rows[r] = ilower + r;
      ncols[r] = rowptr[r + 1] - rowptr[r];
    }
    HYPRE_IJMatrixSetValues(A, n, ncols.data(), rows.data(), cols.data(), vals.data());
    HYPRE_IJMatrixAssemble(A);
    HYPRE_IJMatrixGetObject(A, (void **) &parA);
    assembled = true;
    need_setup = need_setup || setup || !krylov;
  }

  int solve(const std::vector<double> &rhs, std::vector<double> &sol, int &iterations,
            double &relres, std::string &message) override
  {
    const int n = iupper - ilower + 1;
    std::vector<HYPRE_Int> rows(n);
    for (int r = 0; r < n; r++) rows[r] = ilower + r;
    HYPRE_IJVectorInitialize(b);
    HYPRE_IJVectorSetValues(b, n, rows.data(), rhs.data());
    HYPRE_IJVectorAssemble(b);
    HYPRE_IJVectorInitialize(x);
    HYPRE_IJVectorSetValues(x, n, rows.data(), sol.data());
    HYPRE_IJVectorAssemble(x);
    HYPRE_ParVector parb, parx;
    HYPRE_IJVectorGetObject(b, (void **) &parb);
    HYPRE_IJVectorGetObject(x, (void **) &parx);

    double t0 = MPI_Wtime();
    if (need_setup) {
      free_solver();
      make_solver();
      if (method == PCG)
        HYPRE_ParCSRPCGSetup(krylov, parA, parb, parx);
      else
        HYPRE_ParCSRGMRESSetup(krylov, parA, parb, parx);
      need_setup = false;
    }
    const double t1 = MPI_Wtime();
    setup_time += t1 - t0;
    // with a reused preconditioner the Krylov iteration runs on the new matrix and the
    // V-cycle on the hierarchy of the old one
    HYPRE_ClearAllErrors();
    HYPRE_Int its = 0;
    HYPRE_Real res = 0.0;
    int err;
    if (method == PCG) {
      err = HYPRE_ParCSRPCGSolve(krylov, parA, parb, parx);
      HYPRE_PCGGetNumIterations(krylov, &its);
      HYPRE_PCGGetFinalRelativeResidualNorm(krylov, &res);
    } else {
      err = HYPRE_ParCSRGMRESSolve(krylov, parA, parb, parx);
      HYPRE_GMRESGetNumIterations(krylov, &its);
      HYPRE_GMRESGetFinalRelativeResidualNorm(krylov, &res);
    }
    iterations = its;
    relres = res;
    solve_time += MPI_Wtime() - t1;
    HYPRE_IJVectorGetValues(x, n, rows.data(), sol.data());
    if (err && !HYPRE_CheckError(err, HYPRE_ERROR_CONV)) {
      message = "hypre error code " + std::to_string(err);
      HYPRE_ClearAllErrors();
      return 1;
    }
    HYPRE_ClearAllErrors();
    if (!std::isfinite(res) || res > tol) {
      message = "not converged";
      return 1;
    }
    return 0;
  }

 private:
  MPI_Comm comm;
  int ilower, iupper, method;
  double tol;
  int maxiter;
  HYPRE_IJMatrix A;
  HYPRE_ParCSRMatrix parA = nullptr;
  HYPRE_IJVector b, x;
  HYPRE_Solver krylov = nullptr, amg = nullptr;
  bool assembled = false, need_setup = true;

  void make_solver()
  {
    HYPRE_BoomerAMGCreate(&amg);
    HYPRE_BoomerAMGSetPrintLevel(amg, 0);
    HYPRE_BoomerAMGSetCoarsenType(amg, 10);    // HMIS
    HYPRE_BoomerAMGSetInterpType(amg, 6);      // extended+i
    HYPRE_BoomerAMGSetPMaxElmts(amg, 4);
    HYPRE_BoomerAMGSetStrongThreshold(amg, 0.25);
    HYPRE_BoomerAMGSetRelaxType(amg, 8);    // l1 symmetric Gauss-Seidel: keeps PCG symmetric
    HYPRE_BoomerAMGSetNumSweeps(amg, 1);
    HYPRE_BoomerAMGSetMaxIter(amg, 1);
    HYPRE_BoomerAMGSetTol(amg, 0.0);
    if (method == PCG) {
      HYPRE_ParCSRPCGCreate(comm, &krylov);
      HYPRE_PCGSetTol(krylov, tol);
      HYPRE_PCGSetAbsoluteTol(krylov, 0.0);
      HYPRE_PCGSetMaxIter(krylov, maxiter);
      HYPRE_PCGSetTwoNorm(krylov, 1);
      HYPRE_PCGSetRelChange(krylov, 0);
      HYPRE_PCGSetPrintLevel(krylov, 0);
      HYPRE_PCGSetPrecond(krylov, (HYPRE_PtrToSolverFcn) HYPRE_BoomerAMGSolve,
                          (HYPRE_PtrToSolverFcn) HYPRE_BoomerAMGSetup, amg);
    } else {
      HYPRE_ParCSRGMRESCreate(comm, &krylov);
      HYPRE_GMRESSetTol(krylov, tol);
      HYPRE_GMRESSetAbsoluteTol(krylov, 0.0);
      HYPRE_GMRESSetMaxIter(krylov, maxiter);
      HYPRE_GMRESSetKDim(krylov, 50);
      HYPRE_GMRESSetPrintLevel(krylov, 0);
      HYPRE_GMRESSetPrecond(krylov, (HYPRE_PtrToSolverFcn) HYPRE_BoomerAMGSolve,
                            (HYPRE_PtrToSolverFcn) HYPRE_BoomerAMGSetup, amg);
    }
  }

  void free_solver()
  {
    if (krylov) {
      if (method == PCG)
        HYPRE_ParCSRPCGDestroy(krylov);
      else
        HYPRE_ParCSRGMRESDestroy(krylov);
    }
    if (amg) HYPRE_BoomerAMGDestroy(amg);
    krylov = amg = nullptr;
  }
};

}    // namespace

bool LAMMPS_NS::HFRAC_NS::have_linear_solver()
{
  return true;
}

LinearSolver *LAMMPS_NS::HFRAC_NS::make_linear_solver(MPI_Comm comm, int ilower, int iupper,
                                                      int method, double tol, int maxiter)
{
  return new HypreSolver(comm, ilower, iupper, method, tol, maxiter);
}
