/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: Eigen's simplicial LDL^T with sparse rank-one modifications
   L D L^T + alpha w w^T, for the Newton solver of fix hfrac/relax; also its solve over the
   reach of a few dofs, its solve with the negative pivots made positive, and Eigen's solve
   with its backward sweep over a copy of L stored by descending column (solve, below).

   Method C1 of Gill, Golub, Murray and Saunders (1974), along the elimination tree as
   in Davis and Hager (1999). Eigen has none; CHOLMOD's is measured against this one in
   bench/README.md (./hfrac bench cholmod): no faster below about 2e4 discs.
   Measured on the 6,139-disc sample: 0.12 ms per modification, against 2 ms per
   triangular solve and 75 ms per factorisation.
------------------------------------------------------------------------- */

#ifndef LMP_HFRAC_LDLT_H
#define LMP_HFRAC_LDLT_H

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <vector>

namespace LAMMPS_NS {
namespace HFRAC_NS {

  class ModifiableLDLT : public Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> {
    using Base = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>;

   public:
    double work = 0.0;    // entries of L that modifications have visited

    // Eigen's, and the copy of L for the backward sweep (solve) is out of date
    void analyzePattern(const Eigen::SparseMatrix<double> &a)
    {
      Base::analyzePattern(a);
      copied = false;
      solves = 0;
    }
    void factorize(const Eigen::SparseMatrix<double> &a)
    {
      Base::factorize(a);
      copied = false;
      solves = 0;
    }

    /* x = K^-1 b: Eigen's solve (P, L, D^-1, L^T, P^T), its operations in its order (the same
       values), but for where the backward sweep reads L. That sweep runs over the columns in
       descending order and over each column's rows in ascending order, so its reads jump back
       by a column after each column, which the hardware's prefetch does not follow: on a
       200 x 200 packing's factor (1.4e5 unknowns, 1.4e7 entries) it took 22 ms against 7.5 ms
       for the forward sweep, and 7.1 ms for the same entries read in descending order
       throughout. It reads a copy of L laid out by descending column instead (each column's
       rows still ascending), made at the second solve after a factorisation (a single solve,
       of a damped step's factor, does not pay for the copy) and kept by modify. Measured
       (./hfrac bench cholmod, bench/README.md): 16.9 ms against Eigen's 31.8 ms there. */
    Eigen::VectorXd solve(const Eigen::VectorXd &b) const
    {
      if (solves < 2) solves++;
      if (m_info != Eigen::Success || m_matrix.nonZeros() == 0 || solves < 2) return Base::solve(b);
      if (!copied) copy_descending();
      const int n = m_matrix.rows();
      const int *Lp = m_matrix.outerIndexPtr(), *Li = m_matrix.innerIndexPtr();
      const double *Lx = m_matrix.valuePtr();
      const int *perm = m_P.size() ? m_P.indices().data() : nullptr;
      Eigen::VectorXd y(n);
      for (int i = 0; i < n; i++) y[perm ? perm[i] : i] = b[i];
      for (int j = 0; j < n; j++) {    // L y = P b
        const double t = y[j];
        if (t != 0.0)
          for (int q = Lp[j]; q < Lp[j + 1]; q++) y[Li[q]] -= t * Lx[q];
      }
      for (int j = 0; j < n; j++) y[j] = (1.0 / m_diag[j]) * y[j];    // D^-1
      const int nnz = Lp[n];
      const int *Ri = ri.data();
      const double *Rx = rx.data();
      for (int j = n - 1; j >= 0; j--) {    // L^T z = y, column j at nnz - Lp[j + 1] in the copy
        double t = y[j];
        for (int q = nnz - Lp[j + 1], e = nnz - Lp[j]; q < e; q++) t -= Rx[q] * y[Ri[q]];
        y[j] = t;
      }
      Eigen::VectorXd x(n);
      for (int i = 0; i < n; i++) x[i] = y[perm ? perm[i] : i];
      return x;
    }

    // about the entries a factorisation visits (half the sum over columns of count^2): the
    // price of factorising anew, in the units of work
    double factor_work() const
    {
      const int *Lp = m_matrix.outerIndexPtr();
      double sum = 0.0;
      for (int j = 0; j < m_matrix.cols(); j++) {
        const double c = Lp[j + 1] - Lp[j];
        sum += c * c;
      }
      return 0.5 * sum;
    }

    /* L D L^T += alpha v v^T, v nonzero on dofs only (the numbering of the matrix, before
       the fill-reducing permutation). The dofs must form a clique of the matrix's pattern
       (one element's dofs): then every dof v reaches lies on the path from its first dof to
       the root of the elimination tree, and L keeps its pattern. Returns false if a pivot
       would not stay positive, or a dof lies off that path; the factor is then unusable. */
    bool modify(const std::vector<int> &dofs, const double *v, double alpha)
    {
      const int n = m_matrix.rows();
      if (w.size() != n) w = Eigen::VectorXd::Zero(n);
      int j = n;
      for (size_t k = 0; k < dofs.size(); k++) {
        const int pk = m_P.size() ? m_P.indices()[dofs[k]] : dofs[k];
        w[pk] += v[k];
        j = std::min(j, pk);
      }
      const int *Lp = m_matrix.outerIndexPtr(), *Li = m_matrix.innerIndexPtr();
      double *Lx = m_matrix.valuePtr();
      bool ok = true;
      for (; j >= 0 && j < n; j = m_parent[j]) {
        const double p = w[j];
        w[j] = 0.0;
        if (p == 0.0) continue;
        const double d = m_diag[j], dbar = d + alpha * p * p;
        if (!(dbar > 1e-14 * std::fabs(d))) ok = false;
        const double gamma = p * alpha / dbar;
        alpha *= d / dbar;
        m_diag[j] = dbar;
        work += Lp[j + 1] - Lp[j];
        double *R = copied ? rx.data() + shift(Lp, n, j) : nullptr;
        for (int q = Lp[j]; q < Lp[j + 1]; q++) {
          const int i = Li[q];
          w[i] -= p * Lx[q];
          Lx[q] += gamma * w[i];
          if (R) R[q] = Lx[q];
        }
      }
      for (int dof : dofs) {    // a dof off the path: v was not supported on a clique
        const int pk = m_P.size() ? m_P.indices()[dof] : dof;
        if (w[pk] != 0.0) ok = false;
        w[pk] = 0.0;
      }
      return ok;
    }

    /* x = K^-1 b read on the dofs out only, for b nonzero on the dofs in only (the numbering of
       the matrix; x in the order of out). The forward and the backward solve run over the reach
       of those dofs in the elimination tree (their paths to its root) only: a column of L holds
       ancestors of its dof alone, so every entry they read lies in the reach, and the
       operations on it are Eigen's solve's, in its order: the same values. Measured on the
       linear responses of the vertical well (examples/vertical_well): the reach holds 24 % of
       L at 1.2e4 discs and 16 % at 4.9e4. */
    void solve_on(const std::vector<int> &in, const double *b, const std::vector<int> &out,
                  double *x)
    {
      const int n = m_matrix.rows();
      if (w.size() != n) w = Eigen::VectorXd::Zero(n);
      if ((int) mark.size() != n) mark.assign(n, 0);
      auto perm = [&](int dof) {
        return m_P.size() ? m_P.indices()[dof] : dof;
      };
      reach.clear();
      for (const std::vector<int> *list : {&in, &out})
        for (int dof : *list)
          for (int j = perm(dof); j >= 0 && j < n && !mark[j]; j = m_parent[j]) {
            mark[j] = 1;
            reach.push_back(j);
          }
      std::sort(reach.begin(), reach.end());
      for (size_t k = 0; k < in.size(); k++) w[perm(in[k])] = b[k];
      const int *Lp = m_matrix.outerIndexPtr(), *Li = m_matrix.innerIndexPtr();
      const double *Lx = m_matrix.valuePtr();
      for (int j : reach) {    // L y = P b
        const double t = w[j];
        if (t != 0.0)
          for (int q = Lp[j]; q < Lp[j + 1]; q++) w[Li[q]] -= t * Lx[q];
      }
      for (int j : reach) w[j] = (1.0 / m_diag[j]) * w[j];    // D^-1
      // L^T z = y, over the copy by descending column where solve has made it
      const int *Ri = copied ? ri.data() : Li;
      const double *Rx = copied ? rx.data() : Lx;
      for (auto it = reach.rbegin(); it != reach.rend(); ++it) {
        const int j = *it, o = copied ? shift(Lp, n, j) : 0;
        double t = w[j];
        for (int q = Lp[j] + o, e = Lp[j + 1] + o; q < e; q++) t -= Rx[q] * w[Ri[q]];
        w[j] = t;
      }
      for (size_t k = 0; k < out.size(); k++) x[k] = w[perm(out[k])];
      for (int j : reach) w[j] = 0.0, mark[j] = 0;
    }

    // pivots of D below zero: by Sylvester's law of inertia, the negative eigenvalues of the
    // matrix factorised (and modified)
    int negative_pivots() const { return (int) (m_diag.array() < 0.0).count(); }

    /* x = (P^T L |D| L^T P)^-1 b: the factor with its negative pivots made positive, a positive
       definite matrix, so that b . x > 0 for any b != 0 (a descent direction of the potential
       whose negative gradient is b), by the solves of the factor at hand */
    Eigen::VectorXd solve_abs(const Eigen::VectorXd &b)
    {
      const Eigen::VectorXd d = m_diag;
      m_diag = d.cwiseAbs();
      Eigen::VectorXd x = solve(b);
      m_diag = d;
      return x;
    }

   private:
    // L by descending column, each column's rows ascending (solve): column j's entries at
    // nnz - Lp[j + 1]
    mutable std::vector<int> ri;    // a cache: solve is const
    mutable std::vector<double> rx;
    mutable bool copied = false;
    mutable int solves = 0;    // since the last factorisation, up to 2
    // where entry q of L's column j lies in the copy: at q + shift
    static int shift(const int *Lp, int n, int j) { return Lp[n] - Lp[j + 1] - Lp[j]; }
    void copy_descending() const
    {
      const int n = m_matrix.rows();
      const int *Lp = m_matrix.outerIndexPtr(), *Li = m_matrix.innerIndexPtr();
      const double *Lx = m_matrix.valuePtr();
      const int nnz = Lp[n];
      ri.resize(nnz);
      rx.resize(nnz);
      for (int j = 0; j < n; j++) {
        const int o = shift(Lp, n, j);
        for (int q = Lp[j]; q < Lp[j + 1]; q++) {
          ri[o + q] = Li[q];
          rx[o + q] = Lx[q];
        }
      }
      copied = true;
    }

    Eigen::VectorXd w;         // scratch, zero between calls
    std::vector<char> mark;    // scratch of solve_on, zero between calls
    std::vector<int> reach;
  };

}    // namespace HFRAC_NS
}    // namespace LAMMPS_NS

#endif
