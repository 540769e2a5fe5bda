// The plugin's one registry file: registers pair style gnn, and the fix gnn/history that pair gnn
// creates for its contact history, with LAMMPS.

#include "fix_gnn_history.h"
#include "lammpsplugin.h"
#include "pair_gnn.h"

#ifndef GNN_LAMMPS_VERSION
#error "build with -DGNN_LAMMPS_VERSION=\"<version of the LAMMPS headers>\" (scripts/build_plugin.sh does)"
#endif

using namespace LAMMPS_NS;

static Pair *pair_gnn_creator(LAMMPS *lmp)
{
  return new PairGNN(lmp);
}

static Fix *fix_gnn_history_creator(LAMMPS *lmp, int argc, char **argv)
{
  return new FixGnnHistory(lmp, argc, argv);
}

extern "C" void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  lammpsplugin_t plugin;
  auto register_plugin = (lammpsplugin_regfunc) regfunc;

  plugin.version = GNN_LAMMPS_VERSION;
  plugin.style = "pair";
  plugin.name = "gnn";
  plugin.info = "learned (GNN) granular contact model with pair granular fallback";
  plugin.author = "lammps-gnn developers";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &pair_gnn_creator;
  plugin.handle = handle;
  (*register_plugin)(&plugin, lmp);

  plugin.style = "fix";
  plugin.name = "gnn/history";
  plugin.info = "per-atom contact history of pair gnn (created by pair gnn)";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &fix_gnn_history_creator;
  (*register_plugin)(&plugin, lmp);
}
