/* ----------------------------------------------------------------------
   HFRAC: confinement by a prescribed far-field stress.

   The outer boundary of the disc network is the chain of bond-triangle edges that border one
   triangle (from the pores file). Each such edge whose midpoint lies in the region carries
   the traction of the far-field stress s (tension positive, s = -(sxx, sxy; sxy, syy) for
   the compression-positive input): F = s n L on the edge, n its outward normal and L its
   length in the reference state, half on each of its two discs. The forces are dead loads
   (constant during a run), so that the quasi-static relaxation sees a conservative load; for
   a closed loaded polygon the sum of x (x) F over the discs is s times the enclosed area
   exactly, so the volume-averaged stress of the sample in equilibrium is the prescribed one.
   With surround K each loaded disc is also tied by springs (K times half its loaded edges'
   length) to where it is at the end of the first relaxation that reaches tol (the confined
   sample before it fractures): the rock around the sample, which keeps the loads of pieces
   cut off at the boundary. fix hfrac/relax applies the springs (HFRAC_NS::SpringSource).
------------------------------------------------------------------------- */

#include "fix_hfrac_confine.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "hfrac_beam_kernel.h"
#include "hfrac_pore_lattice.h"
#include "modify.h"
#include "region.h"
#include "update.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <tuple>

using namespace LAMMPS_NS;
using namespace FixConst;
using namespace HFRAC_NS;

static constexpr int NVECTOR = 10;

FixHFRACConfine::FixHFRACConfine(LAMMPS *_lmp, int narg, char **arg) :
    Fix(_lmp, narg, arg), sxx(0.0), syy(0.0), sxy(0.0), built(false), nedges(0), length(0.0),
    enclosed(0.0), surround(0.0), anchored(false), version(0)
{
  int iarg = 3;
  bool have_stress = false;
  while (iarg < narg) {
    const char *kw = arg[iarg];
    if (iarg + 2 > narg)
      utils::missing_cmd_args(FLERR, fmt::format("fix hfrac/confine {}", kw), error);
    if (strcmp(kw, "sxx") == 0 || strcmp(kw, "syy") == 0 || strcmp(kw, "sxy") == 0) {
      const double v = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (!std::isfinite(v)) error->all(FLERR, iarg + 1, "Fix hfrac/confine {} must be finite", kw);
      if (strcmp(kw, "sxx") == 0)
        sxx = v;
      else if (strcmp(kw, "syy") == 0)
        syy = v;
      else
        sxy = v;
      have_stress = true;
    } else if (strcmp(kw, "pores") == 0) {
      pores_file = arg[iarg + 1];
      if (utils::trim(pores_file).empty())
        error->all(FLERR, iarg + 1, "Fix hfrac/confine pores needs a file name");
    } else if (strcmp(kw, "region") == 0) {
      region_id = arg[iarg + 1];
    } else if (strcmp(kw, "surround") == 0) {
      surround = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (!std::isfinite(surround) || surround < 0.0 || surround > 1.0)
        error->all(FLERR, iarg + 1, "Fix hfrac/confine surround must lie in [0, 1], not {}",
                   arg[iarg + 1]);
    } else
      error->all(FLERR, iarg, "Unknown fix hfrac/confine keyword {}", kw);
    iarg += 2;
  }
  if (!have_stress) error->all(FLERR, "Fix hfrac/confine needs at least one of sxx, syy, sxy");
  if (pores_file.empty()) error->all(FLERR, "Fix hfrac/confine needs a pores file");
  if (region_id.empty()) error->all(FLERR, "Fix hfrac/confine needs a region");

  vector_flag = 1;
  size_vector = NVECTOR;
  global_freq = 1;
  extvector = 0;
}

int FixHFRACConfine::setmask()
{
  return POST_FORCE;
}

void FixHFRACConfine::init()
{
  if (domain->dimension != 2) error->all(FLERR, "Fix hfrac/confine requires dimension 2");
  if (atom->tag_enable == 0 || !atom->map_style)
    error->all(FLERR, "Fix hfrac/confine requires atom IDs and an atom map");
  if (!domain->get_region_by_id(region_id))
    error->all(FLERR, "Fix hfrac/confine region {} does not exist", region_id);
  if (!built) build();
  if (surround > 0.0) {
    bool relaxer = false;
    for (auto *ifix : modify->get_fix_list())
      relaxer = relaxer || dynamic_cast<HFRAC_NS::Relaxer *>(ifix);
    if (!relaxer) error->all(FLERR, "Fix hfrac/confine surround needs fix hfrac/relax");
  }
}

void FixHFRACConfine::setup(int vflag)
{
  post_force(vflag);
}

/* The boundary edges: those of one triangle; outward is away from the triangle's third disc. */

void FixHFRACConfine::build()
{
  std::vector<char> present;
  const RefGeom geom = gather_reference(lmp, present);
  const auto tri = read_pores_file(lmp, pores_file, "Fix hfrac/confine", present);
  if (tri.empty())
    error->all(FLERR, "Fix hfrac/confine pores file {} has no triangles", pores_file);
  struct Edge {
    tagint u, v, w;    // the edge and the third disc of its triangle
  };
  std::vector<Edge> edges;
  for (auto &t : tri)
    for (int e = 0; e < 3; e++)
      edges.push_back(
          {std::min(t[e], t[(e + 1) % 3]), std::max(t[e], t[(e + 1) % 3]), t[(e + 2) % 3]});
  std::sort(edges.begin(), edges.end(), [](const Edge &a, const Edge &b) {
    return std::tie(a.u, a.v) < std::tie(b.u, b.v);
  });
  Region *region = domain->get_region_by_id(region_id);
  region->prematch();
  force_by_tag.assign(2 * present.size(), 0.0);
  std::vector<double> stiff(present.size(), 0.0);
  const double s[2][2] = {{-sxx, -sxy}, {-sxy, -syy}};    // tension positive
  nedges = 0;
  length = enclosed = 0.0;
  for (size_t k = 0; k < edges.size();) {
    size_t m = k + 1;
    while (m < edges.size() && edges[m].u == edges[k].u && edges[m].v == edges[k].v) m++;
    if (m - k == 1) {
      const Edge &e = edges[k];
      double ex, ey, wx, wy;
      geom.delta(e.u, e.v, ex, ey);
      geom.delta(e.u, e.w, wx, wy);
      const double mx = geom.x[e.u] + 0.5 * ex, my = geom.y[e.u] + 0.5 * ey;
      if (region->match(mx, my, 0.0)) {
        const double L = std::sqrt(ex * ex + ey * ey);
        double nx = ey / L, ny = -ex / L;
        if (nx * wx + ny * wy > 0.0) {    // the third disc is inside: n points out
          nx = -nx;
          ny = -ny;
        }
        const double fx = (s[0][0] * nx + s[0][1] * ny) * L, fy = (s[1][0] * nx + s[1][1] * ny) * L;
        for (tagint t : {e.u, e.v}) {
          force_by_tag[2 * t] += 0.5 * fx;
          force_by_tag[2 * t + 1] += 0.5 * fy;
          stiff[t] += 0.5 * surround * L;
        }
        nedges++;
        length += L;
        enclosed += 0.5 * (mx * nx + my * ny) * L;    // divergence theorem: area of the polygon
      }
    }
    k = m;
  }
  if (nedges == 0)
    error->all(FLERR, "Fix hfrac/confine region {} contains no outer boundary edge", region_id);
  built = true;
  if (surround > 0.0) {    // the stiffnesses now, the anchors after the first relaxation
    spring_by_tag.assign(4 * present.size(), 0.0);
    springs_k = stiff;
  }
  if (comm->me == 0)
    utils::logmesg(lmp,
                   "fix hfrac/confine: {} boundary edges, length {:.6g}, enclosing {:.6g} "
                   "(if closed)\n",
                   nedges, length, enclosed);
}

void FixHFRACConfine::post_force(int)
{
  double **f = atom->f;
  const tagint ntag = force_by_tag.size() / 2 - 1;
  for (int i = 0; i < atom->nlocal; i++) {
    const tagint t = atom->tag[i];
    if (t > ntag || !(atom->mask[i] & groupbit)) continue;
    f[i][0] += force_by_tag[2 * t];
    f[i][1] += force_by_tag[2 * t + 1];
  }
}

/* A loaded disc in a loose piece (no beam path to a held disc: fix hfrac/relax holds it where
   it came loose) has its traction carried by that hold, not by the rock: the sample no longer
   holds the confinement there (a boundary crushed off under the tractions, or a fracture
   through to the loaded boundary). Checked after every relaxation that reached tol. */
bool FixHFRACConfine::relaxed(int)
{
  HFRAC_NS::Relaxer *relaxer = HFRAC_NS::find_relaxer(modify);
  if (!relaxer) return false;
  const tagint ntag = force_by_tag.size() / 2 - 1;
  int nmine = 0, nall;
  tagint first = MAXTAGINT, first_all;    // the lowest tag among them
  for (int i = 0; i < atom->nlocal; i++) {
    const tagint t = atom->tag[i];
    if (t > ntag || !(atom->mask[i] & groupbit)) continue;
    if (force_by_tag[2 * t] == 0.0 && force_by_tag[2 * t + 1] == 0.0) continue;
    if (!relaxer->is_loose(t)) continue;
    first = std::min(first, t);
    nmine++;
  }
  MPI_Allreduce(&nmine, &nall, 1, MPI_INT, MPI_SUM, world);
  MPI_Allreduce(&first, &first_all, 1, MPI_LMP_TAGINT, MPI_MIN, world);
  if (nall > 0 && surround > 0.0 && !anchored)
    error->all(FLERR,
               "Fix hfrac/confine: {} loaded boundary discs (the first atom {}) are loose in the "
               "first relaxation, before the surround's springs are tied: hold at least one disc "
               "there (see doc)",
               nall, first_all);
  if (nall > 0)
    error->all(FLERR,
               "Fix hfrac/confine: {} loaded boundary discs (the first atom {}) came loose from "
               "the held network at step {}: the sample cannot hold the confinement sxx {} syy "
               "{} sxy {} there (see doc)",
               nall, first_all, update->ntimestep, sxx, syy, sxy);
  if (surround > 0.0 && !anchored) {
    // the springs are tied where the loaded discs are now: they carry no load in this state
    std::vector<double> mine(spring_by_tag.size(), 0.0);
    for (int i = 0; i < atom->nlocal; i++) {
      const tagint t = atom->tag[i];
      if (t > ntag || !(atom->mask[i] & groupbit) || springs_k[t] == 0.0) continue;
      mine[4 * t] = springs_k[t];
      mine[4 * t + 1] = atom->x[i][0];
      mine[4 * t + 2] = atom->x[i][1];
      mine[4 * t + 3] = quat_angle_z(atom->quat[i]);
    }
    MPI_Allreduce(mine.data(), spring_by_tag.data(), mine.size(), MPI_DOUBLE, MPI_SUM, world);
    anchored = true;
    version++;
  }
  return false;
}

double FixHFRACConfine::compute_vector(int n)
{
  if (n == 0) return nedges;
  if (n == 1) return length;
  if (n == 2) return enclosed;
  // the surround's reaction: net x and y, and its summed magnitudes against the tractions'
  if (n >= 5) {
    double loc[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0}, all[6];
    const tagint ntag = force_by_tag.size() / 2 - 1;
    for (int i = 0; i < atom->nlocal; i++) {
      const tagint t = atom->tag[i];
      if (t > ntag || !(atom->mask[i] & groupbit)) continue;
      loc[2] += std::hypot(force_by_tag[2 * t], force_by_tag[2 * t + 1]);
      if (!anchored || spring_by_tag[4 * t] == 0.0) continue;
      double d[3] = {atom->x[i][0] - spring_by_tag[4 * t + 1],
                     atom->x[i][1] - spring_by_tag[4 * t + 2], 0.0};
      domain->minimum_image(d);
      const double k = spring_by_tag[4 * t];
      loc[0] -= k * d[0];
      loc[1] -= k * d[1];
      loc[3] += k * std::hypot(d[0], d[1]);
      loc[4] -= atom->x[i][0] * k * d[0];    // x F, F the spring's force on the disc
      loc[5] -= atom->x[i][1] * k * d[1];
    }
    MPI_Allreduce(loc, all, 6, MPI_DOUBLE, MPI_SUM, world);
    if (n < 7) return all[n - 5];
    if (n == 7) return all[2] > 0.0 ? all[3] / all[2] : 0.0;
    return enclosed > 0.0 ? all[n - 4] / enclosed : 0.0;
  }
  double sum = 0.0;    // net applied force (0 for a closed boundary)
  for (size_t t = 0; t < force_by_tag.size() / 2; t++) sum += force_by_tag[2 * t + (n - 3)];
  return sum;
}
