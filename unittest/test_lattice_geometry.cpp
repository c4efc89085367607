// GoogleTest checks of the flow lattice's geometry (hfrac_lattice_geometry.h), outside LAMMPS:
// the circumcentre, the node-edge distances whose sum is the throat length (the two-point flux
// exact for a linear pressure on a Delaunay pair), and the plane fit of the pressure gradient.
#include "hfrac_lattice_geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace LAMMPS_NS::HFRAC_NS;

TEST(LatticeGeometry, CircumcentreIsEquidistant)
{
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 0; n < 100; n++) {
    const double bx = u(rng), by = u(rng), cx = u(rng), cy = u(rng);
    if (std::fabs(bx * cy - by * cx) < 1e-3) continue;    // nearly degenerate
    double ox, oy;
    circumcentre(bx, by, cx, cy, ox, oy);
    const double r0 = std::hypot(ox, oy), r1 = std::hypot(ox - bx, oy - by),
                 r2 = std::hypot(ox - cx, oy - cy);
    EXPECT_NEAR(r1, r0, 1e-9 * r0);
    EXPECT_NEAR(r2, r0, 1e-9 * r0);
  }
}

TEST(LatticeGeometry, NodeEdgeDistance)
{
  // equilateral triangle of side 1: the centre is 1 / (2 sqrt 3) from every edge
  const double px[3] = {0.0, 1.0, 0.5}, py[3] = {0.0, 0.0, std::sqrt(3.0) / 2};
  for (int e = 0; e < 3; e++)
    EXPECT_NEAR(node_edge_distance(px, py, e, (e + 1) % 3), 1.0 / (2.0 * std::sqrt(3.0)), 1e-14);
  // obtuse at vertex 2: the centre lies beyond the longest edge (0, 1), a negative distance
  const double qx[3] = {0.0, 2.0, 1.0}, qy[3] = {0.0, 0.0, 0.3};
  EXPECT_LT(node_edge_distance(qx, qy, 0, 1), 0.0);
  EXPECT_GT(node_edge_distance(qx, qy, 1, 2), 0.0);
}

TEST(LatticeGeometry, TwoPointFluxExactForLinearPressure)
{
  // two triangles on either side of the edge (0, 0)-(1, 0.2), a Delaunay pair (the opposite
  // angles sum below pi); for p = a + g . x the flux g . n w through the edge equals the
  // two-point flux w (p(c2) - p(c1)) / l, l the sum of the node distances
  const double ux = 1.0, uy = 0.2, w = std::hypot(ux, uy);
  const double a[2] = {0.4, 0.9}, b[2] = {0.7, -0.8};    // third vertices above and below
  const double gx = 0.3, gy = -1.7;
  auto p = [&](double x, double y) {
    return 2.0 + gx * x + gy * y;
  };
  double o1x, o1y, o2x, o2y;
  circumcentre(ux, uy, a[0], a[1], o1x, o1y);
  circumcentre(ux, uy, b[0], b[1], o2x, o2y);
  const double p1x[3] = {0.0, ux, a[0]}, p1y[3] = {0.0, uy, a[1]};
  const double p2x[3] = {0.0, ux, b[0]}, p2y[3] = {0.0, uy, b[1]};
  const double l = node_edge_distance(p1x, p1y, 0, 1) + node_edge_distance(p2x, p2y, 0, 1);
  ASSERT_GT(l, 0.0);
  // the unit normal from triangle 1's side to triangle 2's
  const double nx = uy / w, ny = -ux / w;
  EXPECT_NEAR(w * (p(o2x, o2y) - p(o1x, o1y)) / l, w * (gx * nx + gy * ny), 1e-12);
}

TEST(LatticeGeometry, PlaneFitIsExactForLinearFields)
{
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double a = 0.7, gx = -2.0, gy = 0.5;
  for (int ns : {3, 4, 7}) {
    std::vector<std::array<double, 2>> d;
    for (int k = 0; k < ns; k++) d.push_back({u(rng), u(rng)});
    std::vector<std::array<double, 3>> w;
    plane_fit_weights(d, w);
    double fa = 0.0, fx = 0.0, fy = 0.0;
    for (int k = 0; k < ns; k++) {
      const double pk = a + gx * d[k][0] + gy * d[k][1];
      fa += w[k][0] * pk;
      fx += w[k][1] * pk;
      fy += w[k][2] * pk;
    }
    EXPECT_NEAR(fa, a, 1e-12);
    EXPECT_NEAR(fx, gx, 1e-12);
    EXPECT_NEAR(fy, gy, 1e-12);
  }
}

TEST(LatticeGeometry, PlaneFitDegenerateSamples)
{
  const double a = 0.7, gx = -2.0, gy = 0.5;
  auto fit = [&](const std::vector<std::array<double, 2>> &d, double &fa, double &fx, double &fy) {
    std::vector<std::array<double, 3>> w;
    plane_fit_weights(d, w);
    fa = fx = fy = 0.0;
    for (size_t k = 0; k < d.size(); k++) {
      const double pk = a + gx * d[k][0] + gy * d[k][1];
      fa += w[k][0] * pk;
      fx += w[k][1] * pk;
      fy += w[k][2] * pk;
    }
  };
  double fa, fx, fy;
  // samples on a line along (1, 1): the gradient along it only, the value exact
  fit({{-1.0, -1.0}, {0.5, 0.5}, {2.0, 2.0}}, fa, fx, fy);
  EXPECT_NEAR(fa, a, 1e-12);
  EXPECT_NEAR(fx, 0.5 * (gx + gy), 1e-12);
  EXPECT_NEAR(fy, 0.5 * (gx + gy), 1e-12);
  // one sample: its value, no gradient
  fit({{0.3, -0.2}}, fa, fx, fy);
  EXPECT_NEAR(fa, a + gx * 0.3 - gy * 0.2, 1e-12);
  EXPECT_EQ(fx, 0.0);
  EXPECT_EQ(fy, 0.0);
  // none: nothing
  std::vector<std::array<double, 3>> w;
  plane_fit_weights({}, w);
  EXPECT_TRUE(w.empty());
}
