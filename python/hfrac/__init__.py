"""HFRAC Python helpers: disc networks, LAMMPS data files, and running LAMMPS with the plugin."""
from .network import Network, triangular_lattice, write_data  # noqa: F401
