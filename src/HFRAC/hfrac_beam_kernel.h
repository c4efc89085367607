/* -*- c++ -*- ----------------------------------------------------------
   HFRAC: hydraulic fracturing of brittle rock, a LAMMPS plugin package.
   The rotational elastic beam of Huang, Mattson and Podgornay, eqs. 1-3,
   as one kernel shared by bond_style hfrac/beam (compute and single),
   its tests and the relaxation. Header only, no LAMMPS dependency.
------------------------------------------------------------------------- */

#ifndef LMP_HFRAC_BEAM_KERNEL_H
#define LMP_HFRAC_BEAM_KERNEL_H

#include <cmath>
#include <cstdint>

namespace LAMMPS_NS {
namespace HFRAC_NS {

  static constexpr double PI = 3.14159265358979323846;

  // wrap an angle into (-pi, pi]
  inline double wrap_angle(double a)
  {
    if (a > PI || a <= -PI) a -= 2.0 * PI * std::floor((a + PI) / (2.0 * PI));
    if (a <= -PI) a += 2.0 * PI;
    return a;
  }

  /* atan2(y, x), with a short series where the angle is small (|y| <= x / 8): the rotations of
     discs and chords in a beam network nearly always are, and std::atan2 was 9 % of the
     tension test's run time (perf). The series is exact to rounding there: its first omitted
     term is below 1e-22 of the result. */
  inline double small_atan2(double y, double x)
  {
    if (!(x > 0.0) || std::fabs(y) > 0.125 * x) return std::atan2(y, x);
    const double t = y / x, t2 = t * t;
    // atan t = sum_k (-1)^k t^(2k+1) / (2k+1), k = 0 .. 10, by Horner in t^2
    double p = 1.0 / 21.0;
    p = -1.0 / 19.0 + t2 * p;
    p = 1.0 / 17.0 + t2 * p;
    p = -1.0 / 15.0 + t2 * p;
    p = 1.0 / 13.0 + t2 * p;
    p = -1.0 / 11.0 + t2 * p;
    p = 1.0 / 9.0 + t2 * p;
    p = -1.0 / 7.0 + t2 * p;
    p = 1.0 / 5.0 + t2 * p;
    p = -1.0 / 3.0 + t2 * p;
    p = 1.0 + t2 * p;
    return t * p;
  }

  // rotation of the chord r = (rx, ry) from the reference chord u0 = (ux0, uy0), in (-pi, pi]
  inline double chord_rotation(double rx, double ry, double ux0, double uy0)
  {
    return small_atan2(ux0 * ry - uy0 * rx, ux0 * rx + uy0 * ry);
  }

  // rotation angle about z of a unit quaternion (w, x, y, z) that rotates about z
  inline double quat_angle_z(const double *q)
  {
    return 2.0 * small_atan2(q[3], q[0]);
  }

  struct BeamConstants {
    double kn;     // normal stiffness (force / length)
    double ks;     // shear stiffness (force), eq. 1
    double Phi;    // shear-deformation factor of eq. 2
  };

  // The inputs of one beam: geometry relative to the reference state and its constants
  struct BeamInput {
    double rx, ry;          // x_j - x_i
    double d0;              // stress-free length
    double ux0, uy0;        // reference chord x_j - x_i
    double dth_i, dth_j;    // disc rotations since the reference state
    BeamConstants c;
    double epsc, phic;    // eq. 3 thresholds
  };

  // Everything the kernel gives for one beam i-j. The force is the one on j (on i it is the
  // opposite); torques are about z. phi_i, phi_j are the disc rotations measured against the
  // rotation of the chord: phi = (theta - theta0) - (alpha - alpha0).
  struct BeamResult {
    double d;         // current centre distance
    double strain;    // (d - d0) / d0
    double phi_i, phi_j;
    double fn;          // normal force, positive in tension: k_n (d - d0) + U_bend / d
    double fs;          // shear force (M_i + M_j) / d = k_s (phi_i + phi_j) / 2, eq. 1
    double m_i, m_j;    // beam end moments of eq. 2
    double f_j[2];      // force on j; force on i is -f_j
    double t_i, t_j;    // torques on i and j (= -m_i, -m_j)
    double energy;      // U_n + U_bend
  };

  /* Energy of the beam (derivation on doc/bond_hfrac_beam.rst):
       U = k_n (d - d0)^2 / 2
         + (k_s d / 24) [ (4 + Phi) (phi_i^2 + phi_j^2) + 2 (2 - Phi) phi_i phi_j ]
     with d the current length. dU/dtheta_i is eq. 2 exactly, the chord-rotation derivative
     gives the shear force of eq. 1 exactly, and dU/dd adds U_bend / d to the normal force,
     a term of second order in the rotations that the paper omits.
     rx, ry: x_j - x_i;  d0: stress-free length;  ux0, uy0: the reference chord x_j - x_i
     (any length: only its direction is used);
     dth_i, dth_j: disc rotations since the reference state. */
  inline void beam_kernel(double rx, double ry, double d0, double ux0, double uy0, double dth_i,
                          double dth_j, const BeamConstants &c, BeamResult &out)
  {
    const double d = std::sqrt(rx * rx + ry * ry);
    const double nx = rx / d, ny = ry / d;
    const double sx = -ny, sy = nx;
    const double dalpha = chord_rotation(rx, ry, ux0, uy0);
    const double pi_ = wrap_angle(dth_i - dalpha);
    const double pj = wrap_angle(dth_j - dalpha);
    const double a = 4.0 + c.Phi, b = 2.0 - c.Phi;
    const double bend = (c.ks / 24.0) * (a * (pi_ * pi_ + pj * pj) + 2.0 * b * pi_ * pj);
    const double stretch = d - d0;

    out.d = d;
    out.strain = stretch / d0;
    out.phi_i = pi_;
    out.phi_j = pj;
    out.m_i = (c.ks * d / 12.0) * (a * pi_ + b * pj);
    out.m_j = (c.ks * d / 12.0) * (a * pj + b * pi_);
    out.fn = c.kn * stretch + bend;
    out.fs = (out.m_i + out.m_j) / d;
    // F_j = -dU/dx_j = -fn n + fs s   (dd/dx_j = n, dalpha/dx_j = s / d, dU/dalpha = -(m_i + m_j))
    out.f_j[0] = -out.fn * nx + out.fs * sx;
    out.f_j[1] = -out.fn * ny + out.fs * sy;
    out.t_i = -out.m_i;
    out.t_j = -out.m_j;
    out.energy = 0.5 * c.kn * stretch * stretch + d * bend;
  }

  /* Exact Hessian of the beam energy (second derivatives of beam_kernel's energy) in the order
     (x_i, y_i, theta_i, x_j, y_j, theta_j), row-major 6 x 6. Used by the Newton relaxation. */
  inline void beam_hessian(double rx, double ry, double d0, double ux0, double uy0, double dth_i,
                           double dth_j, const BeamConstants &c, double *H)
  {
    const double d = std::sqrt(rx * rx + ry * ry);
    const double n[2] = {rx / d, ry / d}, s[2] = {-ry / d, rx / d};
    const double dalpha = chord_rotation(rx, ry, ux0, uy0);
    const double pi_ = wrap_angle(dth_i - dalpha), pj = wrap_angle(dth_j - dalpha);
    const double a = 4.0 + c.Phi, b = 2.0 - c.Phi;
    const double B = (c.ks / 24.0) * (a * (pi_ * pi_ + pj * pj) + 2.0 * b * pi_ * pj);
    const double Bi = (c.ks / 12.0) * (a * pi_ + b * pj), Bj = (c.ks / 12.0) * (a * pj + b * pi_);
    const double Bii = c.ks * a / 12.0, Bij = c.ks * b / 12.0;
    // partial derivatives of U(d, alpha, theta_i, theta_j)
    const double Ud = c.kn * (d - d0) + B, Ua = -d * (Bi + Bj);
    const double Udd = c.kn, Uda = -(Bi + Bj), Udi = Bi, Udj = Bj;
    const double Uaa = d * (2.0 * Bii + 2.0 * Bij), Uai = -d * (Bii + Bij), Uaj = -d * (Bij + Bii);
    const double Uii = d * Bii, Uij = d * Bij, Ujj = d * Bii;
    double Hrr[2][2], Hri[2], Hrj[2];
    for (int p = 0; p < 2; p++) {
      for (int q = 0; q < 2; q++)
        Hrr[p][q] = Udd * n[p] * n[q] + (Uda / d - Ua / (d * d)) * (n[p] * s[q] + s[p] * n[q]) +
            (Uaa / (d * d) + Ud / d) * s[p] * s[q];
      Hri[p] = Udi * n[p] + Uai * s[p] / d;
      Hrj[p] = Udj * n[p] + Uaj * s[p] / d;
    }
    // r = x_j - x_i: d/dx_i = -d/dr, d/dx_j = +d/dr
    for (int k = 0; k < 36; k++) H[k] = 0.0;
    auto at = [H](int r, int q) -> double & {
      return H[6 * r + q];
    };
    for (int p = 0; p < 2; p++) {
      for (int q = 0; q < 2; q++) {
        at(p, q) = Hrr[p][q];
        at(3 + p, 3 + q) = Hrr[p][q];
        at(p, 3 + q) = -Hrr[p][q];
        at(3 + p, q) = -Hrr[p][q];
      }
      at(p, 2) = at(2, p) = -Hri[p];
      at(3 + p, 2) = at(2, 3 + p) = Hri[p];
      at(p, 5) = at(5, p) = -Hrj[p];
      at(3 + p, 5) = at(5, 3 + p) = Hrj[p];
    }
    at(2, 2) = Uii;
    at(5, 5) = Ujj;
    at(2, 5) = at(5, 2) = Uij;
  }

  // eq. 3: tau = (eps / eps_c)^2 + max(|phi_i|, |phi_j|) / phi_c; with compression off only
  // tensile strain counts
  inline double beam_overload(const BeamResult &r, double eps_c, double phi_c, bool compression)
  {
    const double eps = compression ? r.strain : (r.strain > 0.0 ? r.strain : 0.0);
    const double phi = std::fabs(r.phi_i) > std::fabs(r.phi_j) ? std::fabs(r.phi_i)
                                                               : std::fabs(r.phi_j);
    return (eps / eps_c) * (eps / eps_c) + phi / phi_c;
  }

  /* Per-bond random constants from a counter-based hash of (seed, lower tag, higher tag, stream),
     so they do not depend on the number of ranks, on atom order or on restarts. */
  inline uint64_t splitmix64(uint64_t z)
  {
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }

  inline double hash_uniform(uint64_t seed, uint64_t lo, uint64_t hi, uint64_t counter)
  {
    uint64_t h = splitmix64(seed);
    h = splitmix64(h ^ lo);
    h = splitmix64(h ^ (hi * 0xd6e8feb86659fd93ULL));
    h = splitmix64(h ^ counter);
    return ((h >> 11) + 0.5) * (1.0 / 9007199254740992.0);    // in (0, 1)
  }

  static constexpr int MAX_REDRAW = 64;

  /* Gaussian draw N(mean, sd) for stream 'stream' of a bond, redrawn while not positive (the
     result is the normal distribution truncated to > 0). With mean > 0 a draw fails with
     probability below 1/2, so the fallback to the mean after MAX_REDRAW failures (probability
     below 2^-64) is there only to bound the loop. */
  inline double hash_positive_gaussian(uint64_t seed, uint64_t lo, uint64_t hi, int stream,
                                       double mean, double sd)
  {
    if (sd <= 0.0) return mean;
    for (int k = 0; k < MAX_REDRAW; k++) {
      const uint64_t ctr = (uint64_t) stream * 2 * MAX_REDRAW + 2 * k;
      const double u1 = hash_uniform(seed, lo, hi, ctr);
      const double u2 = hash_uniform(seed, lo, hi, ctr + 1);
      const double g = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * PI * u2);
      const double v = mean + sd * g;
      if (v > 0.0) return v;
    }
    return mean;
  }

}    // namespace HFRAC_NS
}    // namespace LAMMPS_NS

#endif
