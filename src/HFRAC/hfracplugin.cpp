/* ----------------------------------------------------------------------
   HFRAC plugin: registers every style of the package with LAMMPS.
------------------------------------------------------------------------- */

#include "lammpsplugin.h"
#include "version.h"

#include "bond_hfrac_beam.h"
#include "fix_hfrac_confine.h"
#include "fix_hfrac_flow.h"
#include "fix_hfrac_relax.h"
#include "pair_hfrac_contact.h"

using namespace LAMMPS_NS;

static Bond *beam_creator(LAMMPS *lmp)
{
  return new BondHFRACBeam(lmp);
}

static Pair *contact_creator(LAMMPS *lmp)
{
  return new PairHFRACContact(lmp);
}

static Fix *flow_creator(LAMMPS *lmp, int argc, char **argv)
{
  return new FixHFRACFlow(lmp, argc, argv);
}

static Fix *confine_creator(LAMMPS *lmp, int argc, char **argv)
{
  return new FixHFRACConfine(lmp, argc, argv);
}

static Fix *relax_creator(LAMMPS *lmp, int argc, char **argv)
{
  return new FixHFRACRelax(lmp, argc, argv);
}

extern "C" void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  auto register_plugin = (lammpsplugin_regfunc) regfunc;
  lammpsplugin_t plugin;
  plugin.version = LAMMPS_VERSION;
  plugin.author = "HFRAC developers";
  plugin.handle = handle;

  plugin.style = "bond";
  plugin.name = "hfrac/beam";
  plugin.info = "HFRAC rotational elastic beam bond (Huang et al. eqs. 1-3)";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &beam_creator;
  (*register_plugin)(&plugin, lmp);

  plugin.style = "pair";
  plugin.name = "hfrac/contact";
  plugin.info = "HFRAC linear repulsion of unbonded discs";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &contact_creator;
  (*register_plugin)(&plugin, lmp);

  plugin.style = "fix";
  plugin.name = "hfrac/relax";
  plugin.info = "HFRAC quasi-static relaxation and one-beam-at-a-time breaking";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &relax_creator;
  (*register_plugin)(&plugin, lmp);

  plugin.name = "hfrac/confine";
  plugin.info = "HFRAC confinement by a far-field stress on the outer boundary";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &confine_creator;
  (*register_plugin)(&plugin, lmp);

  plugin.name = "hfrac/flow";
  plugin.info = "HFRAC flow on the conjugate lattice, solved with hypre";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &flow_creator;
  (*register_plugin)(&plugin, lmp);
}
