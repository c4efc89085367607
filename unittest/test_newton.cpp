// GoogleTest checks of the Newton linear algebra of fix hfrac/relax (hfrac_newton.h), outside
// LAMMPS: assembly from element blocks, the solve, the factor following changed elements, the
// removal of a beam from matrix and factor, the damped solve and the solve over the reach of a
// few dofs (hfrac_ldlt.h solve_on), each against a dense solve of the matrix the elements make;
// and the solve over the copy of L by descending column and the product by node blocks against
// Eigen's own, bit for bit.
#include "hfrac_newton.h"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

using namespace LAMMPS_NS::HFRAC_NS;

namespace {

constexpr double REG = 1e-10;

// nx x ny discs (tags 1 .. n), elements between grid and diagonal neighbours (random PSD
// blocks, "beams"), the discs of the first column held (mobile index -1)
struct Case {
  int nx, ny, nmobile = 0;
  std::vector<int> index;       // tag -> mobile index or -1
  std::vector<double> elems;    // sorted by element_less

  Case(int nx_, int ny_, std::mt19937 &rng) : nx(nx_), ny(ny_), index(nx_ * ny_ + 1, -1)
  {
    for (int y = 0; y < ny; y++)
      for (int x = 1; x < nx; x++) index[1 + y * nx + x] = nmobile++;
    std::normal_distribution<double> g;
    auto element = [&](int ta, int tb) {
      double el[ELEM] = {};
      el[EL_A] = index[ta];
      el[EL_B] = index[tb];
      el[EL_TLO] = ta;
      el[EL_THI] = tb;
      el[EL_KIND] = KIND_BEAM;
      Eigen::MatrixXd B(6, 4);
      for (int k = 0; k < 24; k++) B.data()[k] = g(rng);
      Eigen::MatrixXd H = B * B.transpose() + 0.5 * Eigen::MatrixXd::Identity(6, 6);
      for (int p = 0; p < 6; p++)
        for (int q = 0; q < 6; q++) el[EL_H + 6 * p + q] = H(p, q);
      elems.insert(elems.end(), el, el + ELEM);
    };
    for (int y = 0; y < ny; y++)
      for (int x = 0; x < nx; x++) {
        const int t = 1 + y * nx + x;
        if (x + 1 < nx) element(t, t + 1);
        if (y + 1 < ny) element(t, t + nx);
        if (x + 1 < nx && y + 1 < ny) element(t, t + nx + 1);
      }
  }
  size_t nel() const { return elems.size() / ELEM; }

  // the dense matrix of a list of elements, with the regularisation of fill()
  Eigen::MatrixXd dense(const std::vector<double> &e) const
  {
    Eigen::MatrixXd K = REG * Eigen::MatrixXd::Identity(3 * nmobile, 3 * nmobile);
    for (size_t k = 0; k < e.size() / ELEM; k++) {
      const double *el = &e[ELEM * k];
      const int idx[2] = {(int) el[EL_A], (int) el[EL_B]};
      for (int A = 0; A < 2; A++)
        for (int B = 0; B < 2; B++) {
          if (idx[A] < 0 || idx[B] < 0) continue;
          for (int p = 0; p < 3; p++)
            for (int q = 0; q < 3; q++)
              K(3 * idx[A] + p, 3 * idx[B] + q) += el[EL_H + 6 * (3 * A + p) + 3 * B + q];
        }
    }
    return K;
  }
};

Eigen::VectorXd random_rhs(int n, std::mt19937 &rng)
{
  std::normal_distribution<double> g;
  Eigen::VectorXd r(n);
  for (int k = 0; k < n; k++) r[k] = g(rng);
  return r;
}

// a solver holding the case's elements: pattern built, K filled
void load(NewtonSolver &s, const Case &c)
{
  s.elems = c.elems;
  s.build_pattern(c.nmobile, s.elems, c.nel());
  ASSERT_TRUE(s.fill(c.nmobile, s.elems, c.nel(), REG));
}

double rel_diff(const Eigen::VectorXd &a, const Eigen::VectorXd &b)
{
  return (a - b).norm() / b.norm();
}

}    // namespace

TEST(NewtonSolver, SolveMatchesDense)
{
  std::mt19937 rng(1);
  Case c(6, 5, rng);
  NewtonSolver s;
  load(s, c);
  const Eigen::VectorXd rhs = random_rhs(3 * c.nmobile, rng);
  Eigen::VectorXd du;
  int nlin = 0, nfac = 0;
  ASSERT_EQ(s.solve(rhs, du, 1e-13 * rhs.norm(), 10, nlin, nfac), 0);
  EXPECT_EQ(nfac, 1);    // no factor yet: factorised, then solved with it
  const Eigen::VectorXd ref = c.dense(c.elems).ldlt().solve(rhs);
  EXPECT_LT(rel_diff(du, ref), 1e-10);
  // the factor is K's: CG with it converges in one iteration
  nlin = nfac = 0;
  ASSERT_EQ(s.solve(rhs, du, 1e-9 * rhs.norm(), 10, nlin, nfac), 0);
  EXPECT_EQ(nfac, 0);
  EXPECT_LE(nlin, 2);
  EXPECT_LT(rel_diff(du, ref), 1e-8);
}

TEST(NewtonSolver, FactorFollowsChangedElements)
{
  std::mt19937 rng(2);
  Case c(6, 5, rng);
  NewtonSolver s;
  load(s, c);
  ASSERT_TRUE(s.factor());
  // change a few blocks by more than the threshold, one by less
  std::vector<double> e2 = c.elems;
  std::uniform_real_distribution<double> u(0.5, 1.5);
  for (size_t k : {size_t(0), size_t(7), size_t(19)})
    for (int q = 0; q < 36; q++) e2[ELEM * k + EL_H + q] *= (q % 7 == 0) ? u(rng) : 1.0;
  e2[ELEM * 3 + EL_H] += 1e-9;    // below both thresholds: not followed
  s.elems = e2;
  ASSERT_TRUE(s.follow(1e-6));
  s.fill(c.nmobile, s.elems, c.nel(), REG);
  const Eigen::VectorXd rhs = random_rhs(3 * c.nmobile, rng);
  // the factor now is that of the new matrix to the untracked change: one CG iteration
  const Eigen::VectorXd ref = c.dense(e2).ldlt().solve(rhs);
  Eigen::VectorXd du = s.ldlt.solve(rhs);
  EXPECT_LT(rel_diff(du, ref), 1e-8);
  int nlin = 0, nfac = 0;
  ASSERT_EQ(s.solve(rhs, du, 1e-12 * rhs.norm(), 10, nlin, nfac), 0);
  EXPECT_EQ(nfac, 0);
  EXPECT_LT(rel_diff(du, ref), 1e-10);
}

TEST(NewtonSolver, RemovedBeamLeavesMatrixAndFactor)
{
  std::mt19937 rng(3);
  Case c(5, 5, rng);
  NewtonSolver s;
  load(s, c);
  ASSERT_TRUE(s.factor());
  // remove the element between tags 7 and 8 (both mobile)
  std::vector<double> e2;
  for (size_t k = 0; k < c.nel(); k++) {
    const double *el = &c.elems[ELEM * k];
    if (el[EL_TLO] == 7 && el[EL_THI] == 8) continue;
    e2.insert(e2.end(), el, el + ELEM);
  }
  ASSERT_EQ(e2.size() + ELEM, c.elems.size());
  s.remove(7, 8);
  EXPECT_TRUE(s.have_factor);
  const Eigen::MatrixXd K2 = c.dense(e2);
  const Eigen::VectorXd rhs = random_rhs(3 * c.nmobile, rng);
  const Eigen::VectorXd ref = K2.ldlt().solve(rhs);
  EXPECT_LT(rel_diff(s.ldlt.solve(rhs), ref), 1e-8);    // the factor lost the beam
  EXPECT_LT((Eigen::MatrixXd(s.K) - K2).cwiseAbs().maxCoeff(), 1e-12);    // and so did K
  // removing a beam that is not there changes nothing
  s.remove(1, 25);
  EXPECT_LT((Eigen::MatrixXd(s.K) - K2).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(NewtonSolver, DampedSolveNeedsPositiveDefinite)
{
  std::mt19937 rng(4);
  Case c(4, 4, rng);
  // one element with a strongly negative eigenvalue makes K indefinite
  double *h = &c.elems[ELEM * 5 + EL_H];
  for (int p = 0; p < 6; p++) h[6 * p + p] -= 60.0;
  NewtonSolver s;
  load(s, c);
  const Eigen::MatrixXd K = c.dense(c.elems);
  ASSERT_LT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(K).eigenvalues().minCoeff(), 0.0);
  const Eigen::VectorXd rhs = random_rhs(3 * c.nmobile, rng);
  Eigen::VectorXd du;
  EXPECT_FALSE(s.solve_damped(rhs, du, 1e-4, REG));    // still indefinite
  // damped enough: positive definite, and the solution of (K + mu max(|diag K|, floor)) du = rhs
  // (|diag K|: with diag K itself a negative diagonal entry would never be damped)
  const double mu = 1e3;
  ASSERT_TRUE(s.solve_damped(rhs, du, mu, REG));
  Eigen::MatrixXd Kd = K;
  for (int r = 0; r < Kd.rows(); r++) Kd(r, r) += mu * std::max(std::fabs(K(r, r)), REG);
  EXPECT_LT(rel_diff(du, Kd.ldlt().solve(rhs)), 1e-10);
  EXPECT_GT(du.dot(rhs), 0.0);    // a descent direction of the potential
  EXPECT_FALSE(s.have_factor);    // the factor is not K's any more
}

TEST(NewtonSolver, SolveOnTheReachMatchesTheFullSolve)
{
  std::mt19937 rng(5);
  Case c(30, 20, rng);
  NewtonSolver s;
  load(s, c);
  EXPECT_FALSE(s.exact());    // no factor yet
  ASSERT_TRUE(s.factor());
  EXPECT_TRUE(s.exact());
  // a load on a few dofs of one corner, read there and at a few dofs far off
  const int n = 3 * c.nmobile;
  std::vector<int> in = {0, 1, 5, 40, 41}, out = {0, 2, 41, 300, n - 1, n - 3};
  std::vector<double> b = {1.0, -2.0, 0.5, 3.0, -1.5};
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
  for (size_t k = 0; k < in.size(); k++) rhs[in[k]] = b[k];
  const Eigen::VectorXd full = s.ldlt.solve(rhs);
  std::vector<double> x(out.size());
  for (int pass = 0; pass < 2; pass++) {    // twice: the scratch is clean between calls
    s.ldlt.solve_on(in, b.data(), out, x.data());
    for (size_t k = 0; k < out.size(); k++) EXPECT_EQ(x[k], full[out[k]]) << "dof " << out[k];
  }
  // and the values are K^-1 b
  const Eigen::VectorXd ref = c.dense(c.elems).ldlt().solve(rhs);
  for (size_t k = 0; k < out.size(); k++)
    EXPECT_NEAR(x[k], ref[out[k]], 1e-8 * ref.cwiseAbs().maxCoeff());
  // K filled anew: the factor is not known to be K's until it is K's again
  ASSERT_TRUE(s.fill(c.nmobile, s.elems, c.nel(), REG));
  EXPECT_FALSE(s.exact());
  ASSERT_TRUE(s.factor());
  EXPECT_TRUE(s.exact());
}

TEST(NewtonSolver, SolveAndProductAreEigensBitForBit)
{
  std::mt19937 rng(6);
  Case c(30, 20, rng);
  NewtonSolver s;
  load(s, c);
  ASSERT_TRUE(s.factor());
  const int n = 3 * c.nmobile;
  auto &eigen = static_cast<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> &>(s.ldlt);
  auto same = [&](const Eigen::VectorXd &b) {
    const Eigen::VectorXd x = s.ldlt.solve(b), ref = eigen.solve(b);
    for (int i = 0; i < n; i++) ASSERT_EQ(x[i], ref[i]) << "dof " << i;
  };
  const Eigen::VectorXd rhs = random_rhs(n, rng);
  same(rhs);    // the first solve after a factorisation is Eigen's
  same(rhs);    // the second makes the copy
  same(random_rhs(n, rng));
  // a removed beam: the copy follows the factor's modifications
  s.remove(40, 41);
  ASSERT_TRUE(s.have_factor);
  same(rhs);
  // and the solve over the reach reads the copy, with the same values
  std::vector<int> in = {0, 1, 5}, out = {0, 2, 300, n - 1};
  std::vector<double> b = {1.0, -2.0, 0.5};
  Eigen::VectorXd sparse = Eigen::VectorXd::Zero(n);
  for (size_t k = 0; k < in.size(); k++) sparse[in[k]] = b[k];
  const Eigen::VectorXd ref = eigen.solve(sparse);
  std::vector<double> x(out.size());
  s.ldlt.solve_on(in, b.data(), out, x.data());
  for (size_t k = 0; k < out.size(); k++) EXPECT_EQ(x[k], ref[out[k]]) << "dof " << out[k];
  // a new factorisation: Eigen's solve again until the copy is made anew
  ASSERT_TRUE(s.factor());
  same(rhs);
  same(rhs);
  // CG's product by node blocks
  Eigen::VectorXd y;
  s.product(rhs, y);
  const Eigen::VectorXd Kx = s.K * rhs;
  for (int i = 0; i < n; i++) ASSERT_EQ(y[i], Kx[i]) << "row " << i;
}

// the elements in a shuffled order (beams, contacts on the same pairs, tethers with tlo = thi)
// come out of sort_elements in element_less order, with every value carried along; tags at or
// above 2^31 take the comparison sort, with the same order
TEST(NewtonSolver, SortElementsIsElementLessOrder)
{
  std::mt19937 rng(6);
  Case c(7, 6, rng);
  std::vector<double> all = c.elems;
  const size_t nb = c.nel();
  for (size_t k = 0; k < nb; k += 3) {    // a contact beside every third beam
    all.insert(all.end(), &c.elems[ELEM * k], &c.elems[ELEM * k] + ELEM);
    all[all.size() - ELEM + EL_KIND] = KIND_CONTACT;
    all[all.size() - ELEM + EL_H] += 1.0;
  }
  for (int t = 2; t <= c.nx * c.ny; t += 5) {    // tethers
    double el[ELEM] = {};
    el[EL_A] = c.index[t];
    el[EL_B] = -1;
    el[EL_TLO] = el[EL_THI] = t;
    el[EL_KIND] = KIND_TETHER;
    el[EL_H] = t;
    all.insert(all.end(), el, el + ELEM);
  }
  const size_t n = all.size() / ELEM;
  std::vector<size_t> perm(n);
  for (size_t k = 0; k < n; k++) perm[k] = k;
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<double> shuffled(all.size());
  for (size_t k = 0; k < n; k++)
    std::copy(&all[ELEM * perm[k]], &all[ELEM * perm[k]] + ELEM, &shuffled[ELEM * k]);

  std::vector<size_t> order(n);
  for (size_t k = 0; k < n; k++) order[k] = k;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return element_less(&shuffled[ELEM * a], &shuffled[ELEM * b]);
  });
  std::vector<double> ref(shuffled.size()), out;
  for (size_t k = 0; k < n; k++)
    std::copy(&shuffled[ELEM * order[k]], &shuffled[ELEM * order[k]] + ELEM, &ref[ELEM * k]);
  sort_elements(shuffled, out);
  EXPECT_EQ(out, ref);

  for (size_t k = 0; k < n; k++) {    // tags past the packed keys' range
    shuffled[ELEM * k + EL_TLO] += 3e9;
    shuffled[ELEM * k + EL_THI] += 3e9;
    ref[ELEM * k + EL_TLO] += 3e9;
    ref[ELEM * k + EL_THI] += 3e9;
  }
  sort_elements(shuffled, out);
  EXPECT_EQ(out, ref);
}

// fill() puts every element's blocks where the dense sum has them, the diagonal shift included:
// exactly, since each entry is the same sum in the same order
TEST(NewtonSolver, FillIsTheSumOfTheBlocks)
{
  std::mt19937 rng(7);
  Case c(9, 7, rng);
  NewtonSolver s;
  load(s, c);
  // the dense sum in fill's order: the elements in turn, then the shift
  Eigen::MatrixXd ref = Eigen::MatrixXd::Zero(3 * c.nmobile, 3 * c.nmobile);
  for (size_t k = 0; k < c.nel(); k++) {
    const double *el = &c.elems[ELEM * k];
    const int idx[2] = {(int) el[EL_A], (int) el[EL_B]};
    for (int A = 0; A < 2; A++)
      for (int B = 0; B < 2; B++)
        if (idx[A] >= 0 && idx[B] >= 0)
          for (int p = 0; p < 3; p++)
            for (int q = 0; q < 3; q++)
              ref(3 * idx[A] + p, 3 * idx[B] + q) += el[EL_H + 6 * (3 * A + p) + 3 * B + q];
  }
  ref.diagonal().array() += REG;
  EXPECT_EQ((Eigen::MatrixXd(s.K) - ref).cwiseAbs().maxCoeff(), 0.0);
  // an element outside the pattern is refused, and so is another size
  std::vector<double> extra = c.elems;
  double el[ELEM] = {};
  el[EL_A] = c.index[2];
  el[EL_B] = c.index[c.nx * c.ny];
  el[EL_TLO] = 2;
  el[EL_THI] = c.nx * c.ny;
  extra.insert(extra.end(), el, el + ELEM);
  EXPECT_FALSE(s.fill(c.nmobile, extra, extra.size() / ELEM, REG));
  EXPECT_FALSE(s.fill(c.nmobile - 1, c.elems, c.nel(), REG));
}
