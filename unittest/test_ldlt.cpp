// GoogleTest checks of the rank-one modifications of the LDL^T factor (hfrac_ldlt.h) against
// factorising the modified matrix anew, on a 3-dof-per-node lattice like the Newton matrix.
#include "hfrac_ldlt.h"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <random>
#include <utility>
#include <vector>

using namespace LAMMPS_NS::HFRAC_NS;
using SpMat = Eigen::SparseMatrix<double>;

namespace {

// nx x ny nodes, 3 dofs each, an element (random 6 x 6 PSD block) between grid neighbours and
// diagonal neighbours, plus a diagonal shift so the matrix is definite
struct Lattice {
  int n;
  std::vector<std::pair<int, int>> edges;
  std::vector<Eigen::MatrixXd> blocks;
  SpMat K;

  Lattice(int nx, int ny, std::mt19937 &rng) : n(nx * ny)
  {
    std::normal_distribution<double> g;
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++) {
        const int a = y * nx + x;
        if (x + 1 < nx) edges.emplace_back(a, a + 1);
        if (y + 1 < ny) edges.emplace_back(a, a + nx);
        if (x + 1 < nx && y + 1 < ny) edges.emplace_back(a, a + nx + 1);
      }
    for (size_t e = 0; e < edges.size(); e++) {
      Eigen::MatrixXd B(6, 3);
      for (int k = 0; k < 18; k++) B.data()[k] = g(rng);
      blocks.push_back(B * B.transpose());
    }
    std::vector<Eigen::Triplet<double>> t;
    for (int r = 0; r < 3 * n; r++) t.emplace_back(r, r, 0.1);
    for (size_t e = 0; e < edges.size(); e++) add(t, e, blocks[e], 1.0);
    K.resize(3 * n, 3 * n);
    K.setFromTriplets(t.begin(), t.end());
  }

  std::vector<int> dofs(size_t e) const
  {
    const int a = edges[e].first, b = edges[e].second;
    return {3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2};
  }

  void add(std::vector<Eigen::Triplet<double>> &t, size_t e, const Eigen::MatrixXd &H,
           double sign) const
  {
    const std::vector<int> d = dofs(e);
    for (int p = 0; p < 6; p++)
      for (int q = 0; q < 6; q++) t.emplace_back(d[p], d[q], sign * H(p, q));
  }
};

// factor += sign H through its eigenvectors, as fix hfrac/relax does
bool modify(ModifiableLDLT &f, const std::vector<int> &dofs, const Eigen::MatrixXd &H, double sign)
{
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(sign * H);
  bool ok = true;
  for (int pass = 0; pass < 2; pass++)
    for (int e = 0; e < (int) dofs.size(); e++) {
      const double lam = es.eigenvalues()[e];
      if (lam == 0.0 || (lam > 0.0) != (pass == 0)) continue;
      ok = f.modify(dofs, es.eigenvectors().col(e).data(), lam) && ok;
    }
  return ok;
}

double solve_error(const ModifiableLDLT &f, const SpMat &K)
{
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(K.rows(), -1.0, 2.0);
  const Eigen::VectorXd y = f.solve(K * x);
  return (y - x).norm() / x.norm();
}

}    // namespace

// remove 40 elements and change 40 more (both signs of eigenvalues): the modified factor
// solves the modified matrix as well as a new factorisation does
TEST(ModifiableLDLT, MatchesRefactorisation)
{
  std::mt19937 rng(7);
  Lattice lat(12, 10, rng);
  ModifiableLDLT f;
  f.compute(lat.K);
  ASSERT_EQ(f.info(), Eigen::Success);
  EXPECT_LT(solve_error(f, lat.K), 1e-12);

  std::vector<Eigen::Triplet<double>> t;
  for (int r = 0; r < 3 * lat.n; r++) t.emplace_back(r, r, 0.1);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (size_t e = 0; e < lat.edges.size(); e++) {
    if (e % 5 == 0 && e < 200) {    // removed
      EXPECT_TRUE(modify(f, lat.dofs(e), lat.blocks[e], -1.0));
      continue;
    }
    Eigen::MatrixXd H = lat.blocks[e];
    if (e % 5 == 1 && e < 200) {    // changed by a symmetric, indefinite perturbation
      Eigen::MatrixXd R(6, 6);
      for (int k = 0; k < 36; k++) R.data()[k] = u(rng);
      const Eigen::MatrixXd D = 0.5 * (R + R.transpose());
      EXPECT_TRUE(modify(f, lat.dofs(e), D, 1.0));
      H += D;
    }
    lat.add(t, e, H, 1.0);
  }
  SpMat K2(3 * lat.n, 3 * lat.n);
  K2.setFromTriplets(t.begin(), t.end());
  // the new matrix has to stay definite for the check to mean anything
  Eigen::SimplicialLDLT<SpMat> fresh(K2);
  ASSERT_EQ(fresh.info(), Eigen::Success);
  ASSERT_GT(fresh.vectorD().minCoeff(), 0.0);
  EXPECT_LT(solve_error(f, K2), 1e-10);
  EXPECT_GT(f.work, 0.0);
  EXPECT_GT(f.factor_work(), 0.0);
}

// taking an element out twice leaves the matrix indefinite along it: a pivot turns negative
// and modify says so
TEST(ModifiableLDLT, ReportsLossOfDefiniteness)
{
  std::mt19937 rng(3);
  Lattice lat(4, 4, rng);
  ModifiableLDLT f;
  f.compute(lat.K);
  ASSERT_EQ(f.info(), Eigen::Success);
  EXPECT_TRUE(modify(f, lat.dofs(0), lat.blocks[0], -1.0));
  EXPECT_FALSE(modify(f, lat.dofs(0), 2.0 * lat.blocks[0], -1.0));
}

// an indefinite matrix (the lattice with elements taken out past zero, as a tangent with
// negative curvature): negative_pivots counts its negative eigenvalues, and the solve with the
// negative pivots made positive gives b . x > 0 for every b, where the plain solve does not
TEST(ModifiableLDLT, SolveWithNegativePivotsMadePositiveDescends)
{
  std::mt19937 rng(4);
  Lattice lat(6, 5, rng);
  std::vector<Eigen::Triplet<double>> t;
  for (int r = 0; r < 3 * lat.n; r++) t.emplace_back(r, r, 0.1);
  for (size_t e = 0; e < lat.edges.size(); e++)
    lat.add(t, e, lat.blocks[e], e % 7 == 3 ? -1.5 : 1.0);
  SpMat K(3 * lat.n, 3 * lat.n);
  K.setFromTriplets(t.begin(), t.end());
  ModifiableLDLT f;
  f.compute(K);
  ASSERT_EQ(f.info(), Eigen::Success);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es{Eigen::MatrixXd(K)};
  const int nneg = (es.eigenvalues().array() < 0.0).count();
  ASSERT_GT(nneg, 0);
  EXPECT_EQ(f.negative_pivots(), nneg);

  int plain_ascends = 0;
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 50; trial++) {
    Eigen::VectorXd b(3 * lat.n);
    for (int k = 0; k < b.size(); k++) b[k] = g(rng);
    if (trial < 5) b = es.eigenvectors().col(trial % nneg);    // along negative curvature
    const Eigen::VectorXd x = f.solve_abs(b);
    EXPECT_GT(b.dot(x), 0.0);
    if (b.dot(f.solve(b)) <= 0.0) plain_ascends++;
  }
  EXPECT_GT(plain_ascends, 0);
  // the factor is left as it was: it still solves K
  EXPECT_EQ(f.negative_pivots(), nneg);
  const Eigen::VectorXd one = Eigen::VectorXd::Ones(3 * lat.n);
  EXPECT_LT((f.solve(K * one) - one).norm(), 1e-8 * one.norm());
}
