/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: the geometry of the flow lattice of fix hfrac/flow, without LAMMPS: the pore node
   at the circumcentre of its triangle, the node's distance to an edge (the throat length is
   the sum over the edge's two pores), and the least-squares plane through a disc's pressure
   samples that gives the pressure gradient at the disc (eq. 10's force). Header only;
   unit-tested in unittest/test_lattice_geometry.cpp.
------------------------------------------------------------------------- */

#ifndef LMP_HFRAC_LATTICE_GEOMETRY_H
#define LMP_HFRAC_LATTICE_GEOMETRY_H

#include <Eigen/Dense>

#include <array>
#include <cmath>
#include <vector>

namespace LAMMPS_NS {
namespace HFRAC_NS {

  // circumcentre (ox, oy) of the triangle (0, 0), (bx, by), (cx, cy)
  inline void circumcentre(double bx, double by, double cx, double cy, double &ox, double &oy)
  {
    const double D = 2.0 * (bx * cy - by * cx);
    ox = (cy * (bx * bx + by * by) - by * (cx * cx + cy * cy)) / D;
    oy = (bx * (cx * cx + cy * cy) - cx * (bx * bx + by * by)) / D;
  }

  /* Signed distance from the circumcentre of the triangle (px[m], py[m]), m = 0, 1, 2 (vertex
     0 at the origin), to the line of its edge (iu, iv), positive towards the third vertex. On a
     Delaunay lattice the two pores of an edge have their nodes on the edge's perpendicular
     bisector, on either side, so the sum of the two distances is the node distance along the
     edge normal and the two-point flux is exact for a linear pressure; an obtuse triangle's
     centre lies beyond its longest edge (a negative distance). */
  inline double node_edge_distance(const double *px, const double *py, int iu, int iv)
  {
    double ox, oy;
    circumcentre(px[1], py[1], px[2], py[2], ox, oy);
    const int iw = 3 - iu - iv;
    const double ex = px[iv] - px[iu], ey = py[iv] - py[iu], w = std::sqrt(ex * ex + ey * ey);
    double nx = -ey / w, ny = ex / w;
    if (nx * (px[iw] - px[iu]) + ny * (py[iw] - py[iu]) < 0.0) {
      nx = -nx;
      ny = -ny;
    }
    return nx * (ox - px[iu]) + ny * (oy - py[iu]);
  }

  /* Weights of a least-squares plane p = a + g . (x - x_disc) through sample points d_k
     (relative to the disc): a = sum w_k[0] p_k, g = sum (w_k[1], w_k[2]) p_k. A centred fit;
     it needs samples spread in both directions (centred second moments within a factor 100),
     otherwise the gradient is taken along the direction of spread only, and with a single
     sample (or coincident ones) it is zero. Exact for a linear field wherever the samples span
     the plane. */
  inline void plane_fit_weights(const std::vector<std::array<double, 2>> &d,
                                std::vector<std::array<double, 3>> &w)
  {
    const int ns = d.size();
    w.assign(ns, {0.0, 0.0, 0.0});
    if (ns == 0) return;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (auto &q : d) mean += Eigen::Vector2d(q[0], q[1]) / ns;
    Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
    for (auto &q : d) {
      const Eigen::Vector2d e = Eigen::Vector2d(q[0], q[1]) - mean;
      C += e * e.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
    const Eigen::Vector2d ev = es.eigenvalues();
    Eigen::Matrix2d Cpinv = Eigen::Matrix2d::Zero();
    for (int e = 0; e < 2; e++)
      if (ev[e] > 1e-2 * ev[1] && ev[e] > 0.0)
        Cpinv += es.eigenvectors().col(e) * es.eigenvectors().col(e).transpose() / ev[e];
    // g = C^+ sum (d_k - mean) p_k; the value at the disc a = mean p - g . mean
    for (int k = 0; k < ns; k++) {
      const Eigen::Vector2d g = Cpinv * (Eigen::Vector2d(d[k][0], d[k][1]) - mean);
      w[k] = {1.0 / ns - g.dot(mean), g[0], g[1]};
    }
  }

}    // namespace HFRAC_NS
}    // namespace LAMMPS_NS

#endif
