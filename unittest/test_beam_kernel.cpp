// GoogleTest checks of the beam kernel (eqs. 1-3) without LAMMPS: finite differences of the
// energy against forces and torques, and the closed-form two-disc cases.
#include "hfrac_beam_kernel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

using namespace LAMMPS_NS::HFRAC_NS;

namespace {

struct Disc {
  double x, y, th;
};
struct Bond {
  int i, j;
  double d0, alpha0;
  BeamConstants c;
};

// total energy, and forces/torques, of a small bonded network
double network(const std::vector<Disc> &d, const std::vector<Bond> &b, std::vector<double> *g)
{
  double e = 0.0;
  if (g) g->assign(3 * d.size(), 0.0);
  for (const auto &bd : b) {
    BeamResult r;
    beam_kernel(d[bd.j].x - d[bd.i].x, d[bd.j].y - d[bd.i].y, bd.d0, std::cos(bd.alpha0),
                std::sin(bd.alpha0), d[bd.i].th, d[bd.j].th, bd.c, r);
    e += r.energy;
    if (g) {
      (*g)[3 * bd.i] -= r.f_j[0];
      (*g)[3 * bd.i + 1] -= r.f_j[1];
      (*g)[3 * bd.i + 2] += r.t_i;
      (*g)[3 * bd.j] += r.f_j[0];
      (*g)[3 * bd.j + 1] += r.f_j[1];
      (*g)[3 * bd.j + 2] += r.t_j;
    }
  }
  return e;
}

}    // namespace

TEST(BeamKernel, FiniteDifferenceRandomNetworks)
{
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; trial++) {
    const int n = 2 + trial % 9;    // 2..10 discs
    std::vector<Disc> ref(n), cur(n);
    for (int i = 0; i < n; i++) ref[i] = {1.7 * u(rng) * n, 1.7 * u(rng) * n, 0.0};
    std::vector<Bond> bonds;
    for (int i = 0; i < n; i++)
      for (int j = i + 1; j < n; j++) {
        if (j != i + 1 && u(rng) < 0.3) continue;
        const double dx = ref[j].x - ref[i].x, dy = ref[j].y - ref[i].y;
        BeamConstants c{1.0 + 0.3 * u(rng), 0.2 + 0.1 * u(rng), 0.5 + 0.5 * u(rng)};
        bonds.push_back({i, j, std::sqrt(dx * dx + dy * dy), std::atan2(dy, dx), c});
      }
    // random small displacements and rotations (strains and angles of a few percent)
    for (int i = 0; i < n; i++)
      cur[i] = {ref[i].x + 0.05 * u(rng), ref[i].y + 0.05 * u(rng), 0.05 * u(rng)};

    std::vector<double> g;
    network(cur, bonds, &g);
    double gnorm = 0.0;
    for (double v : g) gnorm = std::max(gnorm, std::fabs(v));
    const double h = 1e-6;
    for (int k = 0; k < 3 * n; k++) {
      auto p = cur, m = cur;
      double *vp = (k % 3 == 0) ? &p[k / 3].x : (k % 3 == 1) ? &p[k / 3].y : &p[k / 3].th;
      double *vm = (k % 3 == 0) ? &m[k / 3].x : (k % 3 == 1) ? &m[k / 3].y : &m[k / 3].th;
      *vp += h;
      *vm -= h;
      const double fd = -(network(p, bonds, nullptr) - network(m, bonds, nullptr)) / (2 * h);
      ASSERT_NEAR(g[k], fd, 1e-6 * gnorm) << "trial " << trial << " dof " << k;
    }
  }
}

// eq. 1-2 reference values for a beam along x from disc i at the origin
static const BeamConstants C{1.3, 0.26, 0.7};

TEST(BeamKernel, PureStretch)
{
  BeamResult r;
  const double d0 = 1.1, d = 1.1 * 1.002;
  beam_kernel(d, 0.0, d0, 1.0, 0.0, 0.0, 0.0, C, r);
  const double fn = C.kn * (d - d0);
  EXPECT_NEAR(r.f_j[0], -fn, 1e-10 * fn);    // j is pulled back towards i
  EXPECT_EQ(r.f_j[1], 0.0);
  EXPECT_EQ(r.t_i, 0.0);
  EXPECT_EQ(r.t_j, 0.0);
  EXPECT_NEAR(r.strain, 0.002, 1e-12);
  EXPECT_NEAR(r.energy, 0.5 * C.kn * (d - d0) * (d - d0), 1e-10 * r.energy);
}

TEST(BeamKernel, RelativeRotation)
{
  // disc j turned by phi, disc i fixed, no stretch: eq. 2 moments and eq. 1 shear force
  BeamResult r;
  const double d = 0.9, phi = 3e-3;
  beam_kernel(d, 0.0, d, 1.0, 0.0, 0.0, phi, C, r);
  const double mi = C.ks * d * (C.Phi / 12.0 * (0.0 - phi) + 0.5 * (2.0 / 3.0 * 0.0 + phi / 3.0));
  const double mj = C.ks * d * (C.Phi / 12.0 * (phi - 0.0) + 0.5 * (2.0 / 3.0 * phi + 0.0 / 3.0));
  const double fs = C.ks * 0.5 * (0.0 + phi);
  EXPECT_NEAR(r.m_i, mi, 1e-10 * std::fabs(mi));
  EXPECT_NEAR(r.m_j, mj, 1e-10 * std::fabs(mj));
  EXPECT_NEAR(r.t_i, -mi, 1e-10 * std::fabs(mi));
  EXPECT_NEAR(r.t_j, -mj, 1e-10 * std::fabs(mj));
  EXPECT_NEAR(r.f_j[1], fs, 1e-10 * fs);    // shear force on j along s = +y
  // normal component: k_n (d - d0) = 0 plus the documented second-order term U_bend / d
  const double ubend = (C.ks / 24.0) * ((4 + C.Phi) * phi * phi);
  EXPECT_NEAR(r.f_j[0], -ubend, 1e-10 * ubend);
  // angular momentum balance: torques plus the moment of the force pair vanish
  EXPECT_NEAR(r.t_i + r.t_j + d * r.f_j[1], 0.0, 1e-14);
}

TEST(BeamKernel, TransverseShear)
{
  // j displaced by delta across the beam, no disc rotation: both ends see phi = -dalpha
  BeamResult r;
  const double d0 = 1.0, delta = 1e-3;
  beam_kernel(d0, delta, d0, 1.0, 0.0, 0.0, 0.0, C, r);
  const double d = std::sqrt(d0 * d0 + delta * delta);
  const double dalpha = std::atan2(delta, d0);
  const double phi = -dalpha;
  const double fs = C.ks * 0.5 * (phi + phi);                              // eq. 1
  const double m = C.ks * d * (C.Phi / 12.0 * 0.0 + 0.5 * (phi / 1.0));    // eq. 2, phi_i = phi_j
  EXPECT_NEAR(r.phi_i, phi, 1e-15);
  EXPECT_NEAR(r.fs, fs, 1e-10 * std::fabs(fs));
  EXPECT_NEAR(r.m_i, m, 1e-10 * std::fabs(m));
  EXPECT_NEAR(r.m_j, m, 1e-10 * std::fabs(m));
  // the force on j resolved on the current chord frame
  const double nx = d0 / d, ny = delta / d;
  const double fs_on_j = -r.f_j[0] * ny + r.f_j[1] * nx;
  EXPECT_NEAR(fs_on_j, fs, 1e-10 * std::fabs(fs));
  const double fn =
      C.kn * (d - d0) + (C.ks / 24.0) * ((4 + C.Phi) * 2 * phi * phi + 2 * (2 - C.Phi) * phi * phi);
  EXPECT_NEAR(-(r.f_j[0] * nx + r.f_j[1] * ny), fn, 1e-10 * std::fabs(fn));
}

TEST(BeamKernel, OverloadEq3)
{
  BeamResult r{};
  r.strain = 0.002;
  r.phi_i = -0.004;
  r.phi_j = 0.001;
  EXPECT_NEAR(beam_overload(r, 0.003, 0.005, false), (2.0 / 3.0) * (2.0 / 3.0) + 0.8, 1e-14);
  r.strain = -0.002;
  EXPECT_NEAR(beam_overload(r, 0.003, 0.005, false), 0.8, 1e-14);
  EXPECT_NEAR(beam_overload(r, 0.003, 0.005, true), (2.0 / 3.0) * (2.0 / 3.0) + 0.8, 1e-14);
}

TEST(BeamKernel, HashGaussianStatistics)
{
  // mean and sd of 20000 draws within 4 standard errors; all draws positive
  const int n = 20000;
  double s = 0, s2 = 0;
  for (int k = 1; k <= n; k++) {
    const double v = hash_positive_gaussian(99, k, k + 1, 0, 1.0, 0.1);
    ASSERT_GT(v, 0.0);
    s += v;
    s2 += v * v;
  }
  const double mean = s / n, sd = std::sqrt(s2 / n - mean * mean);
  EXPECT_NEAR(mean, 1.0, 4 * 0.1 / std::sqrt(n));
  EXPECT_NEAR(sd, 0.1, 4 * 0.1 / std::sqrt(2.0 * n));
  // truncation: mean 0.1, sd 0.1 keeps only positive values
  for (int k = 1; k <= 1000; k++) ASSERT_GT(hash_positive_gaussian(5, k, 2 * k, 1, 0.1, 0.1), 0.0);
  // independent of anything but (seed, tags, stream)
  EXPECT_EQ(hash_positive_gaussian(3, 10, 20, 2, 1.0, 0.1),
            hash_positive_gaussian(3, 10, 20, 2, 1.0, 0.1));
  EXPECT_NE(hash_positive_gaussian(3, 10, 20, 2, 1.0, 0.1),
            hash_positive_gaussian(4, 10, 20, 2, 1.0, 0.1));
}

TEST(BeamKernel, HessianMatchesForceDifferences)
{
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 100; trial++) {
    const double d0 = 1.0 + 0.3 * u(rng), a0 = 3.0 * u(rng);
    const BeamConstants c{1.0 + 0.3 * u(rng), 0.2 + 0.1 * u(rng), 1.0 + u(rng)};
    double q[6] = {0.02 * u(rng),
                   0.02 * u(rng),
                   0.05 * u(rng),
                   d0 * std::cos(a0) + 0.02 * u(rng),
                   d0 * std::sin(a0) + 0.02 * u(rng),
                   0.05 * u(rng)};
    auto grad = [&](const double *v, double *g) {
      BeamResult r;
      beam_kernel(v[3] - v[0], v[4] - v[1], d0, std::cos(a0), std::sin(a0), v[2], v[5], c, r);
      g[0] = r.f_j[0];
      g[1] = r.f_j[1];
      g[2] = -r.t_i;    // dU/dq = -force
      g[3] = -r.f_j[0];
      g[4] = -r.f_j[1];
      g[5] = -r.t_j;
    };
    double H[36];
    beam_hessian(q[3] - q[0], q[4] - q[1], d0, std::cos(a0), std::sin(a0), q[2], q[5], c, H);
    const double h = 1e-6;
    for (int k = 0; k < 6; k++) {
      double qp[6], qm[6], gp[6], gm[6];
      for (int m = 0; m < 6; m++) qp[m] = qm[m] = q[m];
      qp[k] += h;
      qm[k] -= h;
      grad(qp, gp);
      grad(qm, gm);
      for (int m = 0; m < 6; m++) ASSERT_NEAR(H[6 * m + k], (gp[m] - gm[m]) / (2 * h), 1e-6 * c.kn);
    }
  }
}

TEST(BeamKernel, WrapAngle)
{
  EXPECT_NEAR(wrap_angle(3 * PI + 0.1), -PI + 0.1, 1e-12);
  EXPECT_NEAR(wrap_angle(-PI - 0.1), PI - 0.1, 1e-12);
  EXPECT_EQ(wrap_angle(0.25), 0.25);
}

// the short series of small_atan2 against std::atan2, on both sides of its switch at |y| = x/8
// and in all four quadrants (where it hands over to std::atan2)
TEST(BeamKernel, SmallAtan2)
{
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 100000; k++) {
    const double x = std::exp(10.0 * u(rng)) * (k % 4 ? 1.0 : -1.0);
    const double y = x * (k % 2 ? 0.2 : 0.13) * u(rng);
    const double ref = std::atan2(y, x);
    ASSERT_NEAR(small_atan2(y, x), ref, 4e-16 * std::fabs(ref) + 1e-300) << y << " " << x;
  }
  EXPECT_EQ(small_atan2(0.0, 1.0), 0.0);
  EXPECT_EQ(small_atan2(1.0, 0.0), std::atan2(1.0, 0.0));
}
