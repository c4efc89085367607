"""Physical inputs to HFRAC's dimensionless ones and back (paper eqs. 6-8).

The paper scales lengths by L*, times by t* and pressures by the rock's Young's modulus. In a
lattice whose own dimensionless modulus is E_lat (measured by the tension test: 1.28 for
potentials/huang2013.hfrac, 1.6 for the paper's calibrated lattice), one unit of stress is
E0 / E_lat (the paper's rescaling "multiply by E0/1.6"), so

  p        = P / S,                  S = E0 / E_lat           (eq. 8 with E_lat = 1: p = P / E0)
  lambda   = k0 t* / (c_T mu L*^2)                            (matrix diffusivity, eq. 7)
  kmatrix  = k0 / L*^2                                         (so that lambda / kmatrix * b^2/12
                                                                 is the cubic law of eq. 12)
  rate     = q0 t* / (c_T S L*^2)    q0: injected volume per time per unit thickness (m^2/s)
  fstore   = 1 / (c_T S)                                        (fracture storage of fix hfrac/flow)
  time     = t / t*,  length = x / L*

Units: SI (m, s, Pa, Pa s, m^2, 1/Pa). `Scales.for_lambda` picks t* for a wanted lambda.

Command line:
  python3 -m hfrac.units --E0 30e9 --L 1e-3 --ct 1e-9 --k0 1e-19 --mu 1e-2 --t 1e-6 [--q0 Q] [--P P]
"""
import argparse
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Scales:
    E0: float            # Young's modulus of the rock (Pa)
    L: float             # length scale L* (m): one lattice length unit (about a disc diameter)
    t: float             # time scale t* (s): one LAMMPS time unit
    ct: float            # total compressibility c_T (1/Pa)
    E_lat: float = 1.0   # the lattice's own dimensionless Young's modulus

    def __post_init__(self):
        for name in ("E0", "L", "t", "ct", "E_lat"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, not {v}")

    @property
    def stress(self):
        """Pa per dimensionless unit of stress or pressure."""
        return self.E0 / self.E_lat

    @classmethod
    def for_lambda(cls, lam, k0, mu, E0, L, ct, E_lat=1.0):
        """The scales whose time unit gives the matrix diffusivity lam for permeability k0
        and viscosity mu."""
        return cls(E0=E0, L=L, t=lam * ct * mu * L * L / k0, ct=ct, E_lat=E_lat)

    # physical -> dimensionless
    def pressure(self, P):
        return P / self.stress

    def lam(self, k0, mu):
        return k0 * self.t / (self.ct * mu * self.L ** 2)

    def kmatrix(self, k0):
        return k0 / self.L ** 2

    def rate(self, q0):
        return q0 * self.t / (self.ct * self.stress * self.L ** 2)

    def fstore(self):
        return 1.0 / (self.ct * self.stress)

    def time(self, t):
        return t / self.t

    def length(self, x):
        return x / self.L

    # dimensionless -> physical
    def pressure_si(self, p):
        return p * self.stress

    def rate_si(self, q):
        return q * self.ct * self.stress * self.L ** 2 / self.t

    def permeability_si(self, lam, mu):
        return lam * self.ct * mu * self.L ** 2 / self.t

    def viscosity_si(self, lam, k0):
        return k0 * self.t / (self.ct * lam * self.L ** 2)

    def time_si(self, t):
        return t * self.t

    def length_si(self, x):
        return x * self.L

    def inputs(self, k0, mu, q0=None):
        """The keywords of fix hfrac/flow for a rock of permeability k0 and a fluid of
        viscosity mu (and an injection rate q0 per unit thickness, if given)."""
        d = {"lambda": self.lam(k0, mu), "kmatrix": self.kmatrix(k0), "fstore": self.fstore()}
        if q0 is not None:
            d["rate"] = self.rate(q0)
        return d


def main(argv=None):
    ap = argparse.ArgumentParser(description="HFRAC physical inputs to dimensionless ones")
    ap.add_argument("--E0", type=float, required=True, help="Young's modulus (Pa)")
    ap.add_argument("--Elat", type=float, default=1.0, help="the lattice's modulus (default 1)")
    ap.add_argument("--L", type=float, required=True, help="length scale (m)")
    ap.add_argument("--ct", type=float, required=True, help="total compressibility (1/Pa)")
    ap.add_argument("--k0", type=float, required=True, help="matrix permeability (m^2)")
    ap.add_argument("--mu", type=float, required=True, help="viscosity (Pa s)")
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--t", type=float, help="time scale (s)")
    g.add_argument("--lam", type=float, help="wanted lambda: sets the time scale")
    ap.add_argument("--q0", type=float, help="injection rate per unit thickness (m^2/s)")
    ap.add_argument("--P", type=float, action="append", default=[], help="a pressure (Pa)")
    a = ap.parse_args(argv)
    try:
        if not (a.k0 > 0 and a.mu > 0):
            raise ValueError("k0 and mu must be > 0")
        if a.lam is not None:
            s = Scales.for_lambda(a.lam, a.k0, a.mu, a.E0, a.L, a.ct, a.Elat)
        else:
            s = Scales(a.E0, a.L, a.t, a.ct, a.Elat)
    except ValueError as e:
        ap.error(str(e))
    print(f"time unit {s.t:.6g} s, length unit {s.L:.6g} m, stress unit {s.stress:.6g} Pa")
    for k, v in s.inputs(a.k0, a.mu, a.q0).items():
        print(f"{k} {v:.6g}")
    for P in a.P:
        print(f"pressure {P:.6g} Pa -> {s.pressure(P):.6g}")


if __name__ == "__main__":
    main()
