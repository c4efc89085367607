// CHOLMOD against the relaxation's own factor (Eigen's simplicial LDL^T with the rank-one
// modifications of src/HFRAC/hfrac_ldlt.h), on the tangent stiffness fix hfrac/relax assembles:
// the beam Hessians of a packing's bond network (src/HFRAC/hfrac_beam_kernel.h) at its reference
// state, the discs within 2 diameters of the bottom and top held (the uniaxial sample's bands),
// the fix's regularisation 1e-10 k_n on the diagonal. Per matrix: the numeric factorisation, one
// solve (Eigen's own and hfrac_ldlt.h's over its copy of L by descending column), and one removed
// beam (its block taken out of the factor, then a solve), each the median of several repeats.
// Built and run by bench/cholmod.py.
//   usage: cholmod DATAFILE REPEATS
#include "hfrac_beam_kernel.h"
#include "hfrac_ldlt.h"

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <cholmod.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using namespace LAMMPS_NS::HFRAC_NS;
using SpMat = Eigen::SparseMatrix<double>;

namespace {

struct Beam {
  int a, b;    // mobile indices, -1 held
  double H[36];
};

double now()
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

template <class F> double median_time(int repeats, F f)
{
  std::vector<double> t;
  for (int r = 0; r < repeats; r++) {
    const double t0 = now();
    f();
    t.push_back(now() - t0);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// the beam's block as (dofs, eigenvectors scaled by sqrt(eigenvalue)): the rank-one terms
void rank_one_terms(const Beam &e, std::vector<int> &dofs, std::vector<Eigen::VectorXd> &cols)
{
  std::vector<int> loc;
  const int idx[2] = {e.a, e.b};
  for (int A = 0; A < 2; A++)
    if (idx[A] >= 0)
      for (int p = 0; p < 3; p++) {
        dofs.push_back(3 * idx[A] + p);
        loc.push_back(3 * A + p);
      }
  const int m = dofs.size();
  Eigen::MatrixXd M(m, m);
  for (int p = 0; p < m; p++)
    for (int q = 0; q < m; q++) M(p, q) = e.H[6 * loc[p] + loc[q]];
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M);
  const double lmax = es.eigenvalues().cwiseAbs().maxCoeff();
  for (int k = 0; k < m; k++)
    if (es.eigenvalues()[k] > 1e-14 * lmax)
      cols.push_back(std::sqrt(es.eigenvalues()[k]) * es.eigenvectors().col(k));
}

}    // namespace

int main(int argc, char **argv)
{
  if (argc < 3) {
    std::fprintf(stderr, "usage: cholmod DATAFILE REPEATS [ORDERING]\n");
    return 2;
  }
  const int repeats = std::atoi(argv[2]);
  // CHOLMOD's analysis with this one ordering (2 AMD, 3 METIS, 4 NESDIS); default: its own choice
  const int ordering = argc > 3 ? std::atoi(argv[3]) : -1;
  std::ifstream in(argv[1]);
  std::string line;
  int natoms = 0;
  std::vector<double> x, y, rad;
  std::vector<std::pair<int, int>> bonds;
  while (std::getline(in, line)) {
    if (line.find(" atoms") != std::string::npos) natoms = std::stoi(line);
    if (line.rfind("Atoms", 0) == 0) {
      x.resize(natoms + 1);
      y.resize(natoms + 1);
      rad.resize(natoms + 1);
      std::getline(in, line);
      for (int k = 0; k < natoms; k++) {
        std::getline(in, line);
        std::istringstream s(line);
        int id, type, mol;
        double diam, dens, xx, yy;
        s >> id >> type >> mol >> diam >> dens >> xx >> yy;
        x[id] = xx;
        y[id] = yy;
        rad[id] = 0.5 * diam;
      }
    }
    if (line.rfind("Bonds", 0) == 0) {
      std::getline(in, line);
      while (std::getline(in, line) && !line.empty()) {
        std::istringstream s(line);
        int id, type, i, j;
        s >> id >> type >> i >> j;
        bonds.emplace_back(i, j);
      }
    }
  }
  double ymin = 1e300, ymax = -1e300, dmean = 0.0;
  for (int i = 1; i <= natoms; i++) {
    ymin = std::min(ymin, y[i]);
    ymax = std::max(ymax, y[i]);
    dmean += 2.0 * rad[i] / natoms;
  }
  std::vector<int> index(natoms + 1, -1);
  int nmobile = 0;
  for (int i = 1; i <= natoms; i++)
    if (y[i] > ymin + 2.0 * dmean && y[i] < ymax - 2.0 * dmean) index[i] = nmobile++;
  const int n = 3 * nmobile;

  // beams with the constants of potentials/huang2013.hfrac (k_n ~ N(1, 0.1), k_s = 0.2 k_n)
  std::mt19937 rng(1);
  std::normal_distribution<double> kn(1.0, 0.1);
  std::vector<Beam> beams;
  std::vector<Eigen::Triplet<double>> trip;
  for (auto [i, j] : bonds) {
    Beam e;
    e.a = index[i];
    e.b = index[j];
    if (e.a < 0 && e.b < 0) continue;
    const double rx = x[j] - x[i], ry = y[j] - y[i], d0 = std::sqrt(rx * rx + ry * ry);
    BeamConstants c;
    c.kn = kn(rng);
    c.ks = 0.2 * c.kn;
    c.Phi = 0.0;
    beam_hessian(rx, ry, d0, rx, ry, 0.0, 0.0, c, e.H);
    const int idx[2] = {e.a, e.b};
    for (int A = 0; A < 2; A++)
      for (int B = 0; B < 2; B++)
        if (idx[A] >= 0 && idx[B] >= 0)
          for (int p = 0; p < 3; p++)
            for (int q = 0; q < 3; q++)
              trip.emplace_back(3 * idx[A] + p, 3 * idx[B] + q, e.H[6 * (3 * A + p) + 3 * B + q]);
    beams.push_back(e);
  }
  for (int r = 0; r < n; r++) trip.emplace_back(r, r, 1e-10);
  SpMat K(n, n);
  K.setFromTriplets(trip.begin(), trip.end());
  Eigen::VectorXd rhs = Eigen::VectorXd::Random(n);

  // a beam of both mobile ends near the middle of the sample: its removal walks a long path of
  // the elimination tree, as a crack's beams do
  size_t mid = 0;
  double best = 1e300;
  for (size_t k = 0; k < beams.size(); k++) {
    if (beams[k].a < 0 || beams[k].b < 0) continue;
    const double dist = std::fabs(beams[k].a - 0.5 * nmobile);
    if (dist < best) best = dist, mid = k;
  }
  std::vector<int> dofs;
  std::vector<Eigen::VectorXd> cols;
  rank_one_terms(beams[mid], dofs, cols);

  // Eigen's simplicial LDL^T, as hfrac_newton.h uses it
  ModifiableLDLT ldlt;
  const double e_analyse = median_time(1, [&] {
    ldlt.analyzePattern(K);
  });
  const double e_factor = median_time(repeats, [&] {
    ldlt.factorize(K);
  });
  Eigen::VectorXd xe;
  // Eigen's own solve, and hfrac_ldlt.h's (the same values, its backward sweep over a copy of
  // L by descending column, made by its second solve after a factorisation)
  auto &eigen = static_cast<Eigen::SimplicialLDLT<SpMat> &>(ldlt);
  const double e_solve = median_time(repeats, [&] {
    xe = eigen.solve(rhs);
  });
  ldlt.solve(rhs);
  ldlt.solve(rhs);
  Eigen::VectorXd xd;
  const double d_solve = median_time(repeats, [&] {
    xd = ldlt.solve(rhs);
  });
  if (xd != xe) std::fprintf(stderr, "the solve over the descending copy is not Eigen's\n");
  const double e_resid = (K * xe - rhs).norm() / rhs.norm();
  // the removed beam: its rank-one terms out of the factor, then a solve, as fix hfrac/relax
  // makes them (the copy made; a factorisation restores the factor between repeats, untimed)
  std::vector<double> tr;
  for (int r = 0; r < repeats; r++) {
    ldlt.factorize(K);
    ldlt.solve(rhs);
    ldlt.solve(rhs);
    const double t0 = now();
    for (auto &v : cols) ldlt.modify(dofs, v.data(), -1.0);
    xe = ldlt.solve(rhs);
    tr.push_back(now() - t0);
  }
  std::sort(tr.begin(), tr.end());
  const double e_rm = tr[tr.size() / 2];

  // CHOLMOD: its default (supernodal where it pays, METIS or AMD ordering) for the factor and
  // solve; simplicial LDL^T for the downdate, which needs it
  cholmod_common cc;
  cholmod_start(&cc);
  SpMat Kl = K.triangularView<Eigen::Lower>();
  Kl.makeCompressed();
  cholmod_sparse A;
  A.nrow = A.ncol = n;
  A.nzmax = Kl.nonZeros();
  A.p = Kl.outerIndexPtr();
  A.i = Kl.innerIndexPtr();
  A.nz = nullptr;
  A.x = Kl.valuePtr();
  A.z = nullptr;
  A.stype = -1;    // lower triangle
  A.itype = CHOLMOD_INT;
  A.xtype = CHOLMOD_REAL;
  A.dtype = CHOLMOD_DOUBLE;
  A.sorted = 1;
  A.packed = 1;
  cholmod_dense *b = cholmod_zeros(n, 1, CHOLMOD_REAL, &cc);
  std::copy(rhs.data(), rhs.data() + n, (double *) b->x);
  double c_factor[2], c_solve[2], c_resid[2], c_rm = 0.0, c_lnz = 0.0, c_flops = 0.0;
  const char *mode[2] = {"supernodal", "simplicial"};
  for (int s = 0; s < 2; s++) {
    cc.supernodal = s == 0 ? CHOLMOD_AUTO : CHOLMOD_SIMPLICIAL;
    cc.final_ll = 0;
    if (ordering >= 0) {
      cc.nmethods = 1;
      cc.method[0].ordering = ordering;
    }
    cholmod_factor *L = cholmod_analyze(&A, &cc);
    c_flops = cc.fl;
    c_lnz = cc.lnz;    // nonzeros of L in CHOLMOD's ordering (the same for both modes)
    c_factor[s] = median_time(repeats, [&] {
      cholmod_factorize(&A, L, &cc);
    });
    cholmod_dense *xc = nullptr;
    c_solve[s] = median_time(repeats, [&] {
      if (xc) cholmod_free_dense(&xc, &cc);
      xc = cholmod_solve(CHOLMOD_A, L, b, &cc);
    });
    Eigen::Map<Eigen::VectorXd> xv((double *) xc->x, n);
    c_resid[s] = (K * xv - rhs).norm() / rhs.norm();
    if (s == 0) std::fprintf(stderr, "supernodal factor: is_super %d\n", L->is_super);
    if (s == 1) {    // the removed beam: a rank-k downdate, then a solve
      cholmod_sparse *C = cholmod_allocate_sparse(n, cols.size(), dofs.size() * cols.size(), 1, 1,
                                                  0, CHOLMOD_REAL, &cc);
      int *Cp = (int *) C->p, *Ci = (int *) C->i;
      double *Cx = (double *) C->x;
      // the column entries sorted by row, as CHOLMOD asks
      std::vector<int> order(dofs.size());
      for (size_t k = 0; k < order.size(); k++) order[k] = k;
      std::sort(order.begin(), order.end(), [&](int p, int q) {
        return dofs[p] < dofs[q];
      });
      int nz = 0;
      for (size_t c = 0; c < cols.size(); c++) {
        Cp[c] = nz;
        for (int k : order) {
          Ci[nz] = dofs[k];
          Cx[nz++] = cols[c][k];
        }
      }
      Cp[cols.size()] = nz;
      // updown permutes C itself only if given the permuted rows: apply L's permutation
      cholmod_sparse *Cperm = cholmod_submatrix(C, (int *) L->Perm, n, nullptr, -1, 1, 1, &cc);
      std::vector<double> t;
      for (int r = 0; r < repeats; r++) {
        cholmod_factorize(&A, L, &cc);
        const double t0 = now();
        cholmod_updown(0, Cperm, L, &cc);
        cholmod_free_dense(&xc, &cc);
        xc = cholmod_solve(CHOLMOD_A, L, b, &cc);
        t.push_back(now() - t0);
      }
      std::sort(t.begin(), t.end());
      c_rm = t[t.size() / 2];
      // the downdated factor against Eigen's (both K minus the beam)
      Eigen::Map<Eigen::VectorXd> xd((double *) xc->x, n);
      std::fprintf(stderr, "removal: cholmod and eigen solutions differ by %.2e (relative)\n",
                   (xd - xe).norm() / xe.norm());
      cholmod_free_sparse(&Cperm, &cc);
      cholmod_free_sparse(&C, &cc);
    }
    cholmod_free_dense(&xc, &cc);
    cholmod_free_factor(&L, &cc);
  }
  cholmod_free_dense(&b, &cc);
  cholmod_finish(&cc);
  std::printf("{\"discs\": %d, \"unknowns\": %d, \"nnz_K\": %ld, \"nnz_L_eigen\": %ld, "
              "\"eigen\": {\"analyse\": %.6g, \"factor\": %.6g, \"solve\": %.6g, "
              "\"solve_descending_copy\": %.6g, "
              "\"remove_beam\": %.6g, \"residual\": %.3g}, "
              "\"nnz_L_cholmod\": %.0f, \"flops_cholmod\": %.4g, \"ordering\": %d, "
              "\"cholmod_%s\": {\"factor\": %.6g, \"solve\": %.6g, \"residual\": %.3g}, "
              "\"cholmod_%s\": {\"factor\": %.6g, \"solve\": %.6g, \"remove_beam\": %.6g, "
              "\"residual\": %.3g}}\n",
              natoms, n, (long) K.nonZeros(), (long) ldlt.matrixL().nestedExpression().nonZeros(),
              e_analyse, e_factor, e_solve, d_solve, e_rm, e_resid, c_lnz, c_flops,
              cc.method[cc.selected].ordering, mode[0], c_factor[0], c_solve[0], c_resid[0],
              mode[1], c_factor[1], c_solve[1], c_rm, c_resid[1]);
  return 0;
}
