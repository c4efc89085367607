/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: the linear algebra of fix hfrac/relax's Newton method, without LAMMPS: the sparse
   tangent stiffness K of the mobile discs (3 unknowns each: x, y, rotation) assembled from
   element blocks (beams and contacts), its LDL^T factor kept close to K by rank-one
   modifications (a removed beam, elements that changed since the factorisation;
   hfrac_ldlt.h), the solve (CG preconditioned by the factor, or a new factor) and the damped
   (Levenberg-Marquardt) solve. The fix keeps the outer iteration, the globalisation and the
   breaking policy. Unit-tested in unittest/test_newton.cpp.
------------------------------------------------------------------------- */

#ifndef LMP_HFRAC_NEWTON_H
#define LMP_HFRAC_NEWTON_H

#include "hfrac_ldlt.h"

#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace LAMMPS_NS {
namespace HFRAC_NS {

  // element: two mobile indices (-1: held), the tag pair, the kind (beam or contact), a 6 x 6
  // block ordered (lower tag, higher tag)
  enum { EL_A, EL_B, EL_TLO, EL_THI, EL_KIND, EL_H, ELEM = EL_H + 36 };
  enum { KIND_BEAM, KIND_CONTACT, KIND_TETHER };    // tether: a loose disc tied to its place

  /* An element whose block moved by more than TRACK_REL of its own largest entry (a light
   contact, whose stiffness grows from zero) from the one in the factor is replaced there, as is
   one that moved by more than the caller's absolute threshold (follow) */
  static constexpr double TRACK_REL = 1e-2;

  // lexicographic order of elements by (lower tag, higher tag, kind): a decomposition-independent
  // order for the sums and the updates
  inline bool element_less(const double *a, const double *b)
  {
    if (a[EL_TLO] != b[EL_TLO]) return a[EL_TLO] < b[EL_TLO];
    if (a[EL_THI] != b[EL_THI]) return a[EL_THI] < b[EL_THI];
    return a[EL_KIND] < b[EL_KIND];
  }

  /* out = the elements of in (ELEM values each) in element_less order. The keys (tags below
   2^31, kind below 4) are packed into one integer each and sorted with the element's index: the
   comparisons then read no element (measured on the compression test, examples/uniaxial, perf:
   2.1 % of the run instead of 3.6 % for the indices sorted by element_less). Keys are unique
   (one element per pair and kind), so the order is that of element_less. */
  inline void sort_elements(const std::vector<double> &in, std::vector<double> &out)
  {
    const size_t nel = in.size() / ELEM;
    out.resize(in.size());
    bool packable = true;
    for (size_t k = 0; k < nel && packable; k++)
      packable = in[ELEM * k + EL_TLO] >= 0.0 && in[ELEM * k + EL_TLO] < 2147483648.0 &&
          in[ELEM * k + EL_THI] >= 0.0 && in[ELEM * k + EL_THI] < 2147483648.0 &&
          in[ELEM * k + EL_KIND] >= 0.0 && in[ELEM * k + EL_KIND] < 4.0;
    std::vector<std::pair<uint64_t, size_t>> keys(nel);
    if (packable) {
      for (size_t k = 0; k < nel; k++) {
        const double *e = &in[ELEM * k];
        keys[k] = {
            ((uint64_t) e[EL_TLO] << 33) | ((uint64_t) e[EL_THI] << 2) | (uint64_t) e[EL_KIND], k};
      }
      std::sort(keys.begin(), keys.end());
    } else {
      for (size_t k = 0; k < nel; k++) keys[k] = {0, k};
      std::sort(keys.begin(), keys.end(), [&](const auto &a, const auto &b) {
        return element_less(&in[ELEM * a.second], &in[ELEM * b.second]);
      });
    }
    for (size_t k = 0; k < nel; k++)
      std::copy(&in[ELEM * keys[k].second], &in[ELEM * keys[k].second] + ELEM, &out[ELEM * k]);
  }

  class NewtonSolver {
   public:
    using SpMat = Eigen::SparseMatrix<double>;

    SpMat K;
    ModifiableLDLT ldlt;    // rank-one modifications (hfrac_ldlt.h)
    bool have_factor = false, have_pattern = false;
    bool k_held = false;          // K was filled from held (the factor's elements), not from elems
    std::vector<double> elems;    // the elements K holds, sorted (element_less)
    std::vector<double> held;     // the elements the factor holds, sorted

    // true while the factor is K's own (up to the rounding of its modifications): just
    // factorised from K, or K filled from the elements the factor holds
    bool exact() const { return have_factor && (k_held || fresh); }

    bool factor()
    {
      ldlt.factorize(K);
      have_factor = (ldlt.info() == Eigen::Success);
      fresh = have_factor;
      if (!k_held) held = elems;    // else K already holds the elements of held
      return have_factor;
    }

    // factor += sign x the block H of the element (mobile indices a, b); false if it broke
    bool modify(int a, int b, const double *H, double sign)
    {
      std::vector<int> dofs, loc;
      const int idx[2] = {a, b};
      for (int A = 0; A < 2; A++)
        if (idx[A] >= 0)
          for (int p = 0; p < 3; p++) {
            dofs.push_back(3 * idx[A] + p);
            loc.push_back(3 * A + p);
          }
      if (dofs.empty()) return true;
      const int m = dofs.size();
      Eigen::MatrixXd M(m, m);
      for (int p = 0; p < m; p++)
        for (int q = 0; q < m; q++) M(p, q) = sign * H[6 * loc[p] + loc[q]];
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M);
      const double lmax = es.eigenvalues().cwiseAbs().maxCoeff();
      if (lmax == 0.0) return true;
      const double floor = 1e-14 * lmax;
      // increases first, then decreases: the pivots stay as large as they can
      for (int pass = 0; pass < 2; pass++)
        for (int e = 0; e < m; e++) {
          const double lam = es.eigenvalues()[e];
          if (std::fabs(lam) <= floor || (lam > 0.0) != (pass == 0)) continue;
          if (!ldlt.modify(dofs, es.eigenvectors().col(e).data(), lam)) return false;
        }
      return true;
    }

    /* Bring the factor to K's elements after an assembly: every element whose block moved by
     more than track from the held one, and every new or vanished one, is replaced by rank-one
     modifications. False when a factorisation is due instead. */
    bool follow(double track)
    {
      const size_t n1 = held.size() / ELEM, n2 = elems.size() / ELEM;
      std::vector<std::pair<size_t, size_t>>
          changed;    // (index in held or npos, in elems or npos)
      const size_t none = SIZE_MAX;
      size_t i = 0, j = 0;
      while (i < n1 || j < n2) {
        const double *h = i < n1 ? &held[ELEM * i] : nullptr;
        const double *e = j < n2 ? &elems[ELEM * j] : nullptr;
        if (h && (!e || element_less(h, e))) {
          changed.emplace_back(i++, none);
        } else if (e && (!h || element_less(e, h))) {
          changed.emplace_back(none, j++);
        } else {
          double d = 0.0, m = 0.0;
          for (int q = EL_H; q < ELEM; q++) {
            d = std::max(d, std::fabs(e[q] - h[q]));
            m = std::max(m, std::fabs(e[q]));
          }
          if (d > track || d > TRACK_REL * m) changed.emplace_back(i, j);
          i++;
          j++;
        }
      }
      if (changed.empty()) return true;
      const double budget = ldlt.factor_work();
      ldlt.work = 0.0;
      double dH[36];
      bool ok = true, resize = false;
      for (auto &[ih, ie] : changed) {
        const double *h = ih != none ? &held[ELEM * ih] : nullptr;
        const double *e = ie != none ? &elems[ELEM * ie] : nullptr;
        for (int q = 0; q < 36; q++) dH[q] = (e ? e[EL_H + q] : 0.0) - (h ? h[EL_H + q] : 0.0);
        const double *el = e ? e : h;
        ok = ok && modify((int) el[EL_A], (int) el[EL_B], dH, 1.0);
        if (ldlt.work > budget) return false;    // a factorisation is cheaper than what is left
        if (h && e)
          std::copy(e, e + ELEM, &held[ELEM * ih]);
        else
          resize = true;
      }
      if (!ok) return false;
      if (resize) {    // new or vanished elements: hold the merge
        std::vector<double> merged;
        merged.reserve(elems.size());
        i = j = 0;
        while (i < n1 || j < n2) {
          const double *h = i < n1 ? &held[ELEM * i] : nullptr;
          const double *e = j < n2 ? &elems[ELEM * j] : nullptr;
          if (h && (!e || element_less(h, e))) {
            i++;    // vanished
          } else if (e && (!h || element_less(e, h))) {
            merged.insert(merged.end(), e, e + ELEM);
            j++;
          } else {
            merged.insert(merged.end(), h, h + ELEM);
            i++;
            j++;
          }
        }
        held.swap(merged);
      }
      return true;
    }

    // a removed beam: out of K (the block K holds) and out of the factor (the block it holds)
    void remove(double tlo, double thi)
    {
      double key[ELEM] = {};
      key[EL_TLO] = tlo;
      key[EL_THI] = thi;
      key[EL_KIND] = KIND_BEAM;
      for (std::vector<double> *list : {&elems, &held}) {
        const size_t n = list->size() / ELEM;
        size_t lo = 0, hi = n;    // binary search for the key
        while (lo < hi) {
          const size_t mid = (lo + hi) / 2;
          if (element_less(&(*list)[ELEM * mid], key))
            lo = mid + 1;
          else
            hi = mid;
        }
        if (lo == n) continue;
        double *el = &(*list)[ELEM * lo];
        if (element_less(key, el)) continue;    // not there
        if (list == (k_held ? &held : &elems)) add((int) el[EL_A], (int) el[EL_B], el + EL_H, -1.0);
        if (list == &held && have_factor &&
            !modify((int) el[EL_A], (int) el[EL_B], el + EL_H, -1.0))
          have_factor = false;
        std::fill(el + EL_H, el + ELEM, 0.0);
      }
    }

    /* y = K x: Eigen's product (each row's terms added in ascending column order, the same
       values), with a node's three columns, which have the same rows (the pattern is of 3 x 3
       node blocks), taken together in one pass over their rows: a third of the scattered
       updates of y and of the reads of the row indices. Measured on a 200 x 200 packing's
       tangent (3.0e6 entries, the matrix of bench/cholmod.cpp): 1.3 ms against Eigen's 2.2 ms, the
       same values. */
    void product(const Eigen::VectorXd &x, Eigen::VectorXd &y) const
    {
      const int n = K.cols();
      const int *outer = K.outerIndexPtr(), *inner = K.innerIndexPtr();
      const double *v = K.valuePtr();
      y.setZero(n);
      int j = 0;
      for (; j + 2 < n; j += 3) {
        const int m = outer[j + 1] - outer[j];
        if (outer[j + 2] - outer[j + 1] != m || outer[j + 3] - outer[j + 2] != m) break;
        const double x0 = x[j], x1 = x[j + 1], x2 = x[j + 2];
        const double *v0 = v + outer[j], *v1 = v0 + m, *v2 = v1 + m;
        const int *rows = inner + outer[j];
        for (int k = 0; k < m; k++) {
          double &yr = y[rows[k]];
          yr += v0[k] * x0;
          yr += v1[k] * x1;
          yr += v2[k] * x2;
        }
      }
      for (; j < n; j++)    // not in node blocks (not met: K is assembled by node blocks)
        for (int q = outer[j]; q < outer[j + 1]; q++) y[inner[q]] += v[q] * x[j];
    }

    // CG on K du = rhs preconditioned with the factor; true once |residual| <= stop
    bool pcg(const Eigen::VectorXd &rhs, Eigen::VectorXd &du, double stop, int maxit, int &nlinear)
    {
      du.setZero();
      Eigen::VectorXd r = rhs, z = ldlt.solve(r), p = z;
      double rz = r.dot(z);
      Eigen::VectorXd Kp;
      for (int k = 0; k < maxit; k++) {
        product(p, Kp);
        const double pKp = p.dot(Kp);
        if (!(pKp > 0.0)) return false;
        const double alpha = rz / pKp;
        du += alpha * p;
        r -= alpha * Kp;
        nlinear++;
        if (r.norm() <= stop) return true;
        if (k + 1 == maxit) break;
        z = ldlt.solve(r);
        const double rz_new = r.dot(z);
        p = z + (rz_new / rz) * p;
        rz = rz_new;
      }
      return false;
    }

    /* solve with the present factor while CG converges within maxit iterations, else refactorise
     and solve with the new factor. Returns 0, or 1 if the factorisation failed. */
    int solve(const Eigen::VectorXd &rhs, Eigen::VectorXd &du, double stop, int maxit, int &nlinear,
              int &nfactor)
    {
      if (have_factor && pcg(rhs, du, stop, maxit, nlinear)) return 0;
      nfactor++;
      if (!factor()) return 1;
      // the factor is K's own now: solve with it directly. CG would stop at once on an
      // indefinite K (a negative curvature p^T K p), and return no step at all (measured on
      // in.well, packing seed 1, once the contacts' geometric stiffness is in K)
      du = ldlt.solve(rhs);
      return 0;
    }

    /* Levenberg-Marquardt: (K + mu diag(K)) du = rhs by a factorisation of its own, for when the
     Newton step found no decrease (an indefinite tangent: beams bent or compressed past their
     stability, contacts pressed hard). False unless the damped matrix is positive
     definite. The factor then is not K's: the next assembly factorises anew. */
    bool solve_damped(const Eigen::VectorXd &rhs, Eigen::VectorXd &du, double mu, double floor)
    {
      SpMat Kd = K;
      for (int r = 0; r < Kd.rows(); r++) {
        double &d = Kd.coeffRef(r, r);
        d += mu * std::max(std::fabs(d), floor);    // |d|: a negative diagonal is damped too
      }
      have_factor = fresh = false;
      ldlt.factorize(Kd);
      if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) return false;
      du = ldlt.solve(rhs);
      return du.allFinite();
    }

    /* K += sign x the block H of an element (mobile indices a, b); false if it lies outside the
     pattern. The pattern is made of 3 x 3 node blocks, so the three columns of a node have the
     same rows and one search per block finds all nine entries. */
    bool add(int a, int b, const double *H, double sign)
    {
      double *v = K.valuePtr();
      const int *outer = K.outerIndexPtr();
      const int idx[2] = {a, b};
      for (int A = 0; A < 2; A++)
        for (int B = 0; B < 2; B++) {
          if (idx[A] < 0 || idx[B] < 0) continue;
          const int col = 3 * idx[B];
          const long pos = find_block(idx[A], idx[B]);
          if (pos < 0) return false;
          const long stride = outer[col + 1] - outer[col];
          for (int q = 0; q < 3; q++)
            for (int p = 0; p < 3; p++)
              v[pos + q * stride + p] += sign * H[6 * (3 * A + p) + 3 * B + q];
        }
      return true;
    }

    /* position of entry (3 a, 3 b) in K's value array, -1 if not in the pattern: a search over
     the node blocks of column 3 b (their first rows, every third entry), without branches in its
     loop. With it and the diagonal's positions kept by build_pattern, fill took 6.6 % of the
     compression test (examples/uniaxial, perf) instead of 7.4 %, the search over every entry of
     the column having been half of it. */
    long find_block(int a, int b) const
    {
      const int *outer = K.outerIndexPtr();
      const int col = 3 * b, row = 3 * a;
      const int *base = K.innerIndexPtr() + outer[col];
      int first = 0, m = (outer[col + 1] - outer[col]) / 3;
      while (m > 0) {
        const int half = m >> 1;
        const bool less = base[3 * (first + half)] < row;
        first = less ? first + half + 1 : first;
        m = less ? m - half - 1 : half;
      }
      if (3 * first >= outer[col + 1] - outer[col] || base[3 * first] != row) return -1;
      return outer[col] + 3 * first;
    }

    void build_pattern(int n, const std::vector<double> &e, size_t nelem)
    {
      std::vector<Eigen::Triplet<double>> t;
      t.reserve(9 * (n + 4 * nelem));
      for (int a = 0; a < n; a++)
        for (int p = 0; p < 3; p++)
          for (int q = 0; q < 3; q++) t.emplace_back(3 * a + p, 3 * a + q, 0.0);
      for (size_t k = 0; k < nelem; k++) {
        const int a = (int) e[ELEM * k + EL_A], b = (int) e[ELEM * k + EL_B];
        if (a < 0 || b < 0) continue;
        for (int p = 0; p < 3; p++)
          for (int q = 0; q < 3; q++) {
            t.emplace_back(3 * a + p, 3 * b + q, 0.0);
            t.emplace_back(3 * b + p, 3 * a + q, 0.0);
          }
      }
      K.resize(3 * n, 3 * n);
      K.setFromTriplets(t.begin(), t.end());
      K.makeCompressed();
      diag.resize(3 * n);
      const int *outer = K.outerIndexPtr();
      for (int a = 0; a < n; a++)    // entry (3a + p, 3a + p): p columns on, p rows down
        for (int p = 0; p < 3; p++)
          diag[3 * a + p] = find_block(a, a) + p * (outer[3 * a + 1] - outer[3 * a]) + p;
      ldlt.analyzePattern(K);
      have_pattern = true;
      have_factor = false;
    }

    // fill K from the elements; false if an element lies outside the pattern
    bool fill(int n, const std::vector<double> &e, size_t nelem, double reg)
    {
      fresh = false;
      if ((int) diag.size() != 3 * n) return false;    // another pattern's size
      double *v = K.valuePtr();
      std::fill(v, v + K.nonZeros(), 0.0);
      for (size_t k = 0; k < nelem; k++) {
        const double *el = &e[ELEM * k];
        if (!add((int) el[EL_A], (int) el[EL_B], el + EL_H, 1.0)) return false;
      }
      for (int r = 0; r < 3 * n; r++) v[diag[r]] += reg;
      return true;
    }

   private:
    std::vector<long> diag;    // positions of K's diagonal in its value array
    bool fresh = false;        // the factor is K's: factorised from it, K not filled since
  };

}    // namespace HFRAC_NS
}    // namespace LAMMPS_NS

#endif
