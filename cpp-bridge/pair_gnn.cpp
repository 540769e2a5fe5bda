/* pair_style gnn: LAMMPS front end of the lammps-gnn library. */

#include "pair_gnn.h"

#include "fix_gnn_history.h"
#include "lammps_gnn.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "update.h"
#include "utils.h"

#include <cmath>
#include <cstring>
#include <vector>

using namespace LAMMPS_NS;

// the library's GnnCommFn: ctx is the PairGNN whose compute runs the pass
static void gnn_plugin_comm_forward(void *ctx, double *data, int width)
{
  static_cast<PairGNN *>(ctx)->communicate_values(data, width, false);
}

static void gnn_plugin_comm_reverse(void *ctx, double *data, int width)
{
  static_cast<PairGNN *>(ctx)->communicate_values(data, width, true);
}

// the implicit step's sums over the ranks (its conjugate gradients' dot products)
static void gnn_plugin_comm_sum(void *ctx, double *data, int n)
{
  static_cast<PairGNN *>(ctx)->sum_values(data, n);
}

/* ---------------------------------------------------------------------- */

PairGNN::PairGNN(LAMMPS *lmp) : Pair(lmp)
{
  single_enable = 1;    // compute pair/local: see gnn_single in lammps_gnn.h
  restartinfo = 1;      // write_restart/read_restart: the pair_style and pair_coeff calls
  no_virial_fdotr_compute = 1;    // the library tallies the virial pair by pair
  centroidstressflag = CENTROID_NOTAVAIL;
  finitecutflag = 1;
  comm_forward = 1;    // rigid-body masses of ghosts

  handle = nullptr;
  cutoff_global = -1.0;
  history_len = 0;
  heat = false;
  history_bytes = 0.0;
  list_generation = 0;
  onerad_dynamic = onerad_frozen = maxrad_dynamic = maxrad_frozen = nullptr;
  freeze_group_bit = 0;
  fix_rigid = nullptr;
  mass_rigid = nullptr;
  nmax = 0;
  fix_history = nullptr;
  list_built = false;
  replaying = false;
  model_default = false;
  restoring = false;
  comm_values = nullptr;
  comm_values_width = 0;

  if (gnn_api_version() != GNN_API_VERSION)
    error->all(FLERR, "Pair gnn: library C ABI version {} does not match the plugin's {}",
               gnn_api_version(), GNN_API_VERSION);
  handle = gnn_new();
  if (!handle) error->all(FLERR, "Pair gnn: could not create the library handle");
  single_extra = gnn_single_extra();
  svector = new double[single_extra];

  // compute ID all pair gnn: contacts, fallback, fallback fraction (step), cumulative fallback
  // fraction, inference time (step, s), cumulative inference time (s), shadow mean and max
  // relative deviation (step), why contacts fell back (step): outside the envelope,
  // non-finite prediction, above the Coulomb bound, above max_ratio times the analytic force;
  // then contacts in a blend band (step), and the cumulative work [energy] of the forces
  // relative to the analytic law's over the contacts in a band and over the fully learned ones
  nextra = 18;
  pvector = new double[nextra];
  for (int k = 0; k < nextra; k++) pvector[k] = 0.0;
  learned = false;
  warn_fraction = 0.1;
  warned = false;
  dt_warned = 0.0;
  total_contacts = total_fallback = 0.0;
  total_inference = total_blend_work = total_learned_work = 0.0;

  // the placeholder of fix gnn/history (see pair_gnn.h); a second pair gnn (under pair hybrid)
  // numbers its own
  fix_history_id = "GNN_HISTORY";
  for (int n = 2; modify->get_fix_by_id(fix_history_id) || modify->get_fix_by_id(fix_history_id + "_DUMMY"); n++)
    fix_history_id = "GNN_HISTORY_" + std::to_string(n);
  modify->add_fix(fix_history_id + "_DUMMY all DUMMY");
}

/* ---------------------------------------------------------------------- */

PairGNN::~PairGNN()
{
  if (copymode) return;
  if (modify->get_fix_by_id(fix_history_id)) modify->delete_fix(fix_history_id);
  if (modify->get_fix_by_id(fix_history_id + "_DUMMY")) modify->delete_fix(fix_history_id + "_DUMMY");
  gnn_free(handle);
  delete[] svector;
  delete[] pvector;
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
    delete[] onerad_dynamic;
    delete[] onerad_frozen;
    delete[] maxrad_dynamic;
    delete[] maxrad_frozen;
  }
  memory->destroy(mass_rigid);
}

/* ----------------------------------------------------------------------
   turn a library return code into a LAMMPS error
------------------------------------------------------------------------- */

void PairGNN::check(int rc, const char *what)
{
  if (rc != GNN_OK) error->all(FLERR, "Pair gnn {}: {}", what, gnn_last_error(handle));
}

/* ---------------------------------------------------------------------- */

void PairGNN::allocate()
{
  allocated = 1;
  int n = atom->ntypes;
  memory->create(setflag, n + 1, n + 1, "pair:setflag");
  for (int i = 1; i <= n; i++)
    for (int j = i; j <= n; j++) setflag[i][j] = 0;
  deck_coeff.assign((size_t) (n + 1) * (n + 1), 0);
  memory->create(cutsq, n + 1, n + 1, "pair:cutsq");
  onerad_dynamic = new double[n + 1];
  onerad_frozen = new double[n + 1];
  maxrad_dynamic = new double[n + 1];
  maxrad_frozen = new double[n + 1];
  check(gnn_set_ntypes(handle, n), "setup");
}

/* ----------------------------------------------------------------------
   pair_style gnn none [cutoff X]
   pair_style gnn MODEL [keyword value ...]   (learned model)
------------------------------------------------------------------------- */

void PairGNN::settings(int narg, char **arg)
{
  if (narg < 1)
    error->all(FLERR, "Illegal pair_style gnn command: expected 'pair_style gnn none [cutoff] [keyword value ...]' or "
                      "'pair_style gnn <model file> [cutoff] [keyword value ...]'");
  record_call("pair_style", narg, arg);
  // a pair_style gnn given again starts from no model and default keywords; the coefficients
  // that pair_coeff commands gave stay, as LAMMPS keeps them for a re-specified pair style
  check(gnn_begin_settings(handle), "pair_style");
  for (int k = 0; k < nextra; k++) pvector[k] = 0.0;
  total_contacts = total_fallback = total_inference = 0.0;
  total_blend_work = total_learned_work = 0.0;
  warned = false;
  model_file = arg[0];
  learned = model_file != "none";
  if (learned) check(gnn_load_model(handle, model_file.c_str()), "model");

  // pair granular's optional global cutoff, `pair_style granular 1.5`: `pair_style gnn none 1.5`
  // (or MODEL 1.5) is the keyword cutoff 1.5
  int first = 1;
  if (narg > 1 && utils::is_double(arg[1])) {
    check(gnn_set_option(handle, "cutoff", utils::numeric(FLERR, arg[1], false, lmp)), "pair_style");
    first = 2;
  }
  // the keywords, their kinds and ranges are the library's (src/pair/options.rs)
  for (int iarg = first; iarg < narg; iarg += 2) {
    const std::string key = arg[iarg];
    if (iarg + 1 >= narg)
      error->all(FLERR, "Illegal pair_style gnn command: keyword {} needs a value", key);
    int kind = 0;
    if (gnn_option_kind(handle, key.c_str(), &kind) != GNN_OK)
      error->all(FLERR, "Illegal pair_style gnn command: {}", gnn_last_error(handle));
    const double v = kind == GNN_OPTION_LOGICAL ? utils::logical(FLERR, arg[iarg + 1], false, lmp)
                                                : utils::numeric(FLERR, arg[iarg + 1], false, lmp);
    check(gnn_set_option(handle, key.c_str(), v), "pair_style");
  }
  check(gnn_style_settings(handle, &cutoff_global, &warn_fraction), "pair_style");
  // the fallback defaults to the analytic model recorded in the model file, for every type
  // pair that no pair_coeff command gave coefficients (before this pair_style, with another
  // model or with none: those stay); pair_coeff lines given afterwards replace it for their
  // pairs. When some pairs keep a pair_coeff's, the cross pairs without one are left to mixing
  // from their two types, as pair granular mixes them. What it does is recorded for restart
  // files, whose replay does the same without this block.
  if (learned && domain->box_exist && !restoring) {
    char buf[1024];
    check(gnn_model_analytic(handle, buf, sizeof(buf)), "model");
    if (!allocated) allocate();
    const int n = atom->ntypes;
    int kept = 0;
    for (int i = 1; i <= n; i++)
      for (int j = i; j <= n; j++) kept += deck_coeff_of(i, j) ? 1 : 0;
    auto apply = [&](const std::string &pairs) { coeff_default(utils::split_words(pairs + " " + buf)); };
    if (kept == 0) {
      apply("* *");
    } else {
      for (int i = 1; i <= n; i++)
        if (!deck_coeff_of(i, i)) apply(fmt::format("{} {}", i, i));
      for (int i = 1; i <= n; i++)
        for (int j = i + 1; j <= n; j++)
          if (!deck_coeff_of(i, j) && setflag[i][j]) {
            unset_pair(i, j);
            restart_calls.push_back({"pair_unset", std::to_string(i), std::to_string(j)});
          }
    }
    const int pairs = n * (n + 1) / 2;
    if (comm->me == 0) {
      if (kept == 0)
        utils::logmesg(lmp, "pair gnn: fallback from the model file (until pair_coeff replaces it): {}\n", buf);
      else
        utils::logmesg(lmp, "pair gnn: {} of {} type pairs keep the coefficients of their pair_coeff; the "
                            "other types take the model file's law and the other cross pairs are mixed "
                            "(until pair_coeff replaces them): {}\n",
                       kept, pairs, buf);
    }
  }
}

/* ----------------------------------------------------------------------
   pair_coeff I J <the arguments of pair granular>
------------------------------------------------------------------------- */

void PairGNN::coeff(int narg, char **arg)
{
  if (narg < 3)
    error->all(FLERR, "Incorrect args for pair coefficients: pair_coeff I J <normal model> ... "
                      "tangential <model> ... (the syntax of pair granular)");
  if (!allocated) allocate();
  record_call("pair_coeff", narg, arg);

  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);

  check(gnn_pair_coeff(handle, ilo, ihi, jlo, jhi, narg - 2, arg + 2), "pair_coeff");

  int count = 0;
  for (int i = ilo; i <= ihi; i++)
    for (int j = MAX(jlo, i); j <= jhi; j++) {
      setflag[i][j] = 1;
      deck_coeff_of(i, j) = model_default ? 0 : 1;
      count++;
    }
  if (count == 0) error->all(FLERR, "Incorrect args for pair coefficients");
}

char &PairGNN::deck_coeff_of(int i, int j)
{
  return deck_coeff[(size_t) i * (atom->ntypes + 1) + j];
}

/* ----------------------------------------------------------------------
   pair_coeff with the model file's law (`words`: the type ranges and the law), which a later
   pair_style gnn MODEL replaces; recorded for restart files as pair_coeff_default
------------------------------------------------------------------------- */

void PairGNN::coeff_default(std::vector<std::string> words)
{
  std::vector<char *> argv;
  for (auto &w : words) argv.push_back(&w[0]);
  const bool was = replaying;
  replaying = model_default = true;    // recorded below, not as a deck's pair_coeff
  coeff((int) argv.size(), argv.data());
  replaying = was;
  model_default = false;
  words.insert(words.begin(), "pair_coeff_default");
  restart_calls.push_back(std::move(words));
}

/* ----------------------------------------------------------------------
   type pair (i, j) back to mixing from its two types (no coefficients of its own)
------------------------------------------------------------------------- */

void PairGNN::unset_pair(int i, int j)
{
  if (!allocated) allocate();
  // the library refuses a pair outside 1..ntypes before the setflag entries below are touched
  check(gnn_pair_unset(handle, i, j), "pair_coeff");
  const int a = MIN(i, j), b = MAX(i, j);
  setflag[a][b] = 0;
  deck_coeff_of(a, b) = 0;
}

/* ---------------------------------------------------------------------- */

void PairGNN::init_style()
{
  if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag)
    error->all(FLERR, "Pair gnn requires atom_style sphere (per-atom radius, rmass and omega)");
  if (comm->ghost_velocity == 0)
    error->all(FLERR, "Pair gnn requires ghost atoms store velocity: add 'comm_modify vel yes'");

  // as a sub-style of pair_style hybrid, the type pairs without a pair gnn coefficient are
  // another sub-style's (pair hybrid checks that every pair has one)
  const bool sub_style = force->pair != this;
  // the ranks that share this node's cores, for the network's default thread count
  MPI_Comm node;
  int node_ranks = 1;
  MPI_Comm_split_type(world, MPI_COMM_TYPE_SHARED, comm->me, MPI_INFO_NULL, &node);
  MPI_Comm_size(node, &node_ranks);
  MPI_Comm_free(&node);
  check(gnn_set_node_ranks(handle, node_ranks), "init");
  check(sub_style ? gnn_init_sub_style(handle) : gnn_init(handle), "init");
  // the work sums of compute pair gnn (values 14 and 15) cost a pass over the atoms' velocities
  // per contact: a run without a compute pair, their only reader, leaves them out
  check(gnn_set_work_stats(handle, modify->get_compute_by_style("^pair$").empty() ? 0 : 1), "init");
  if (learned && comm->me == 0) {
    const int threads = gnn_network_threads(handle);
    utils::logmesg(lmp, "pair gnn: network threads per rank: {} ({} rank(s) on this node)\n",
                   threads > 0 ? std::to_string(threads) : std::string("one per core"), node_ranks);
  }
  history_len = gnn_history_len(handle);
  list_built = false;    // until fix gnn/history sees this run's first build

  // a heat model (heat radius, heat area) reads the per-atom temperature and accumulates into
  // the per-atom heatflow, which fix property/atom temperature heatflow provides, as pair
  // granular requires them (a model with only heat none needs neither)
  heat = gnn_conducts_heat(handle) != 0;
  if (heat) {
    if (!atom->temperature_flag)
      error->all(FLERR, "Pair gnn: heat conduction requires the per-atom temperature property: "
                        "add 'fix ID all property/atom temperature heatflow' (and fix heat/flow)");
    if (!atom->heatflow_flag)
      error->all(FLERR, "Pair gnn: heat conduction requires the per-atom heatflow property: "
                        "add 'fix ID all property/atom temperature heatflow' (and fix heat/flow)");
  }
  // the global virial as gran/hooke computes it, from F . r, when every type pair is
  // classic/hooke (as a sub-style, pair hybrid decides)
  no_virial_fdotr_compute = (!sub_style && gnn_virial_fdotr(handle)) ? 0 : 1;
  if (history_len > 0) {
    if (!atom->tag_enable)
      error->all(FLERR, "Pair gnn with a history model requires atom IDs (atom_modify id yes)");
    // the history between list builds, with the atoms (fix gnn/history), in the placeholder's
    // place; a fix of another length is replaced (its records are of other models)
    if (!fix_history || fix_history->values_per_contact() != history_len) {
      const std::string args = fmt::format("{} all gnn/history {}", fix_history_id, history_len);
      Fix *f;
      if (modify->get_fix_by_id(fix_history_id + "_DUMMY"))
        f = modify->replace_fix(fix_history_id + "_DUMMY", args, 1);
      else if (modify->get_fix_by_id(fix_history_id))
        f = modify->replace_fix(fix_history_id, args, 1);
      else
        f = modify->add_fix(args, 1);
      fix_history = dynamic_cast<FixGnnHistory *>(f);
      if (!fix_history) error->all(FLERR, "Pair gnn: could not create fix gnn/history");
    }
  }
  if (fix_history) fix_history->attach(history_len > 0 ? this : nullptr);

  // a message-passing model on several ranks exchanges per-atom values of its pass (up to its
  // latent width + 1), and the implicit step its 6 unknowns per atom, through this pair's
  // communication
  const int width = comm->nprocs > 1 ? gnn_comm_width(handle) : 0;
  comm_forward = MAX(1, width);
  comm_reverse = width;

  check(gnn_check_run(handle, domain->dimension, update->unit_style, update->dt), "model");
  if (learned && comm->me == 0) {
    char buf[2048];
    check(gnn_fallback_mismatch(handle, buf, sizeof(buf)), "model");
    if (buf[0] != '\0' && fallback_warned != buf) {
      error->warning(FLERR, "Pair gnn: {}", buf);
      fallback_warned = buf;
    }
  }
  check_timestep();
  if (learned && comm->me == 0) {
    char buf[1024];
    if (gnn_model_describe(handle, buf, sizeof(buf)) == GNN_OK)
      utils::logmesg(lmp, "pair gnn: model {}: {}\n", model_file, buf);
  }

  // a size list holds the pairs within R_i + R_j + skin; a model in contact beyond touching
  // (jkr) needs the stretched pairs too, and pair granular then asks for a list by the type
  // pairs' cutoffs (init_one: with the pull-off distance), as here
  bool beyond_contact = false;
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      double pulloff = -1.0;
      // a type pair of another sub-style of pair hybrid has no model (an error here)
      if (gnn_pulloff_distance(handle, i, j, 1.0, 1.0, &pulloff) == GNN_OK && pulloff >= 0.0)
        beyond_contact = true;
    }
  neighbor->add_request(this, beyond_contact ? NeighConst::REQ_DEFAULT : NeighConst::REQ_SIZE);

  if (comm->me == 0) {
    for (int i = 1; i <= atom->ntypes; i++)
      for (int j = i; j <= atom->ntypes; j++) {
        char buf[512];
        if (gnn_describe(handle, i, j, buf, sizeof(buf)) == GNN_OK)
          utils::logmesg(lmp, "pair gnn: types {} {}: {}\n", i, j, buf);
      }
    utils::logmesg(lmp, "pair gnn: {} history values per contact\n", history_len);
  }

  // fix freeze: a frozen particle acts as infinitely massive

  auto freezes = modify->get_fix_by_style("^freeze");
  if (freezes.size() > 1) error->all(FLERR, "Pair gnn: only one fix freeze at a time is allowed");
  freeze_group_bit = freezes.empty() ? 0 : freezes.front()->groupbit;

  // fix rigid: contacts use the body mass

  fix_rigid = nullptr;
  for (const auto &ifix : modify->get_fix_list())
    if (ifix->rigid_flag) {
      if (fix_rigid) error->all(FLERR, "Pair gnn: only one fix rigid at a time is allowed");
      fix_rigid = ifix;
    }

  // largest radius per type, including particles that fix pour / fix deposit will insert

  auto pours = modify->get_fix_by_style("^pour");
  auto deposits = modify->get_fix_by_style("^deposit");
  for (int i = 1; i <= atom->ntypes; i++) {
    onerad_dynamic[i] = onerad_frozen[i] = 0.0;
    for (auto &ifix : pours) {
      int itype = i;
      double maxrad = *((double *) ifix->extract("radius", itype));
      if (maxrad > 0.0) onerad_dynamic[i] = maxrad;
    }
    for (auto &ifix : deposits) {
      int itype = i;
      double maxrad = *((double *) ifix->extract("radius", itype));
      if (maxrad > 0.0) onerad_dynamic[i] = maxrad;
    }
  }
  double *radius = atom->radius;
  int *mask = atom->mask;
  int *type = atom->type;
  for (int i = 0; i < atom->nlocal; i++) {
    double *target = (mask[i] & freeze_group_bit) ? onerad_frozen : onerad_dynamic;
    target[type[i]] = MAX(target[type[i]], radius[i]);
  }
  MPI_Allreduce(&onerad_dynamic[1], &maxrad_dynamic[1], atom->ntypes, MPI_DOUBLE, MPI_MAX, world);
  MPI_Allreduce(&onerad_frozen[1], &maxrad_frozen[1], atom->ntypes, MPI_DOUBLE, MPI_MAX, world);
}

/* ----------------------------------------------------------------------
   warn once per timestep value when it is above the stable limit of the contacts (the library's
   gnn_stable_timestep: Rayleigh time of hertz/material particles, sqrt(2 m/k_n) for hooke),
   reduced over ranks
------------------------------------------------------------------------- */

void PairGNN::check_timestep()
{
  double limit = 0.0;
  char buf[512];
  check(gnn_stable_timestep(handle, atom->nlocal, atom->radius, atom->rmass, atom->type, &limit, buf,
                            sizeof(buf)),
        "timestep");
  struct {
    double value;
    int rank;
  } mine = {limit, comm->me}, least;
  MPI_Allreduce(&mine, &least, 1, MPI_DOUBLE_INT, MPI_MINLOC, world);
  if (least.rank != 0) {
    if (comm->me == least.rank) MPI_Send(buf, sizeof(buf), MPI_CHAR, 0, 0, world);
    if (comm->me == 0) MPI_Recv(buf, sizeof(buf), MPI_CHAR, least.rank, 0, world, MPI_STATUS_IGNORE);
  }
  if (comm->me == 0 && update->dt > least.value && update->dt != dt_warned) {
    error->warning(FLERR,
                   "Pair gnn: timestep {:.4e} is {:.2f} times the stable limit of its contacts, {}; "
                   "expect energy to be created in contacts",
                   update->dt, update->dt / least.value, buf);
    dt_warned = update->dt;
  }
}

/* ----------------------------------------------------------------------
   interaction range of types i, j: the pair's or the global cutoff, or else the largest
   contact distance of their particles
------------------------------------------------------------------------- */

double PairGNN::init_one(int i, int j)
{
  double pair_cut = -1.0;
  check(gnn_pair_cutoff(handle, i, j, &pair_cut), "init");
  // where the range comes from, numbered as gnn_check_reach takes it: 1 the pair's cutoff, 0
  // the global one, 2 the particles' largest contact distance
  const int source = pair_cut > 0.0 ? 1 : cutoff_global > 0.0 ? 0 : 2;
  const double cut = source == 1 ? pair_cut : source == 0 ? cutoff_global : contact_range(i, j);

  // a range of many periodic box widths would make millions of ghost copies of each atom
  // (LAMMPS builds them without a word): refused, with the widths (for a triclinic box, the
  // distances between opposite faces, as comm measures the ghost cutoff)
  double width[3] = {domain->prd[0], domain->prd[1], domain->prd[2]};
  if (domain->triclinic) {
    const double *h = domain->h_inv;
    width[0] = 1.0 / sqrt(h[0] * h[0] + h[5] * h[5] + h[4] * h[4]);
    width[1] = 1.0 / sqrt(h[1] * h[1] + h[3] * h[3]);
    width[2] = 1.0 / h[2];
  }
  check(gnn_check_reach(handle, i, j, source, cut, neighbor->skin, width,
                        domain->periodicity, domain->dimension),
        "init");
  return cut;
}

/* ----------------------------------------------------------------------
   the largest contact distance of the particles of types i, j
------------------------------------------------------------------------- */

double PairGNN::contact_range(int i, int j)
{
  bool known = (maxrad_dynamic[i] > 0.0 && maxrad_dynamic[j] > 0.0) ||
      (maxrad_dynamic[i] > 0.0 && maxrad_frozen[j] > 0.0) ||
      (maxrad_frozen[i] > 0.0 && maxrad_dynamic[j] > 0.0);
  if (known) {
    // a model in contact beyond touching (jkr) widens it by the pull-off distance of the
    // largest particles, dynamic or frozen, as pair granular does
    double cutoff = maxrad_dynamic[i] + maxrad_dynamic[j];
    double pulloff = 0.0;
    check(gnn_pulloff_distance(handle, i, j, maxrad_dynamic[i], maxrad_dynamic[j], &pulloff), "init");
    if (pulloff >= 0.0) {
      cutoff += pulloff;
      check(gnn_pulloff_distance(handle, i, j, maxrad_frozen[i], maxrad_dynamic[j], &pulloff), "init");
      cutoff = MAX(cutoff, maxrad_frozen[i] + maxrad_dynamic[j] + pulloff);
      check(gnn_pulloff_distance(handle, i, j, maxrad_dynamic[i], maxrad_frozen[j], &pulloff), "init");
      cutoff = MAX(cutoff, maxrad_dynamic[i] + maxrad_frozen[j] + pulloff);
    }
    return cutoff;
  }

  // no particle of type i or j exists yet: use the largest contact distance of any type
  double cutmax = 0.0;
  for (int k = 1; k <= atom->ntypes; k++) {
    cutmax = MAX(cutmax, 2.0 * maxrad_dynamic[k]);
    cutmax = MAX(cutmax, 2.0 * maxrad_frozen[k]);
  }
  return cutmax;
}

/* ----------------------------------------------------------------------
   LAMMPS's per-atom arrays and the pair's neighbour list, as the C ABI takes them
------------------------------------------------------------------------- */

void PairGNN::fill_inputs(GnnAtoms &atoms, GnnNeighList &nl)
{
  const int nall = atom->nlocal + atom->nghost;
  const bool have = nall > 0;
  atoms.nlocal = atom->nlocal;
  atoms.nall = nall;
  atoms.x = have ? atom->x[0] : nullptr;
  atoms.v = have ? atom->v[0] : nullptr;
  atoms.omega = have ? atom->omega[0] : nullptr;
  atoms.radius = atom->radius;
  atoms.rmass = atom->rmass;
  atoms.type_ = atom->type;
  atoms.tag = atom->tag;
  atoms.mask = atom->mask;
  atoms.freeze_groupbit = freeze_group_bit;
  atoms.mass_rigid = fix_rigid ? mass_rigid : nullptr;
  atoms.temperature = heat ? atom->temperature : nullptr;

  fill_list(nl);
}

void PairGNN::fill_list(GnnNeighList &nl)
{
  nl.inum = list->inum;
  nl.ilist = list->ilist;
  nl.numneigh = list->numneigh;
  nl.firstneigh = list->firstneigh;
  nl.build = list_generation;
}

/* ----------------------------------------------------------------------
   fix gnn/history: the contacts that hold history (false: no list built yet)
------------------------------------------------------------------------- */

bool PairGNN::history_export(int nall, std::vector<int> &i, std::vector<int> &j, std::vector<double> &values_ij,
                             std::vector<double> &values_ji)
{
  i.clear();
  j.clear();
  values_ij.clear();
  values_ji.clear();
  if (!list || !list_built || history_len == 0) return false;
  GnnNeighList nl;
  fill_list(nl);
  int64_t count = 0;
  if (gnn_history_export(handle, &nl, nall, 0, nullptr, nullptr, nullptr, nullptr, &count) != GNN_OK)
    error->one(FLERR, "Pair gnn contact history at step {}: {}", update->ntimestep, gnn_last_error(handle));
  if (count == 0) return true;
  i.resize(count);
  j.resize(count);
  values_ij.resize(count * history_len);
  values_ji.resize(count * history_len);
  if (gnn_history_export(handle, &nl, nall, count, i.data(), j.data(), values_ij.data(), values_ji.data(), &count) !=
      GNN_OK)
    error->one(FLERR, "Pair gnn contact history at step {}: {}", update->ntimestep, gnn_last_error(handle));
  return true;
}

/* ----------------------------------------------------------------------
   fix gnn/history: a list was built; its pairs take their history from the per-atom records
------------------------------------------------------------------------- */

void PairGNN::history_import(int nall, const int *key, const int *nrecords, const double *const *records)
{
  if (!list) return;
  list_generation++;
  list_built = true;
  GnnAtoms atoms;
  GnnNeighList nl;
  fill_inputs(atoms, nl);
  atoms.mass_rigid = nullptr;    // not needed here, and sized at the next force call
  if (atoms.nall != nall) error->one(FLERR, "Pair gnn contact history: {} atoms, the fix has {}", atoms.nall, nall);
  if (gnn_history_import(handle, &atoms, &nl, key, nrecords, records) != GNN_OK)
    error->one(FLERR, "Pair gnn contact history at step {}: {}", update->ntimestep, gnn_last_error(handle));
}

/* ----------------------------------------------------------------------
   the calls restart files replay
------------------------------------------------------------------------- */

void PairGNN::record_call(const char *what, int narg, char **arg)
{
  if (replaying) return;
  std::vector<std::string> call{what};
  for (int k = 0; k < narg; k++) call.emplace_back(arg[k]);
  restart_calls.push_back(std::move(call));
}

/* ----------------------------------------------------------------------
   restart file: every pair_style and pair_coeff call of this style (proc 0 writes)
------------------------------------------------------------------------- */

void PairGNN::write_restart(FILE *fp)
{
  // the first call marks a file that records what settings() did to the coefficients
  std::vector<std::vector<std::string>> all{{"pair_gnn_calls", "2"}};
  all.insert(all.end(), restart_calls.begin(), restart_calls.end());
  const int ncalls = (int) all.size();
  fwrite(&ncalls, sizeof(int), 1, fp);
  for (const auto &call : all) {
    const int nwords = (int) call.size();
    fwrite(&nwords, sizeof(int), 1, fp);
    for (const auto &w : call) {
      const int n = (int) w.size();
      fwrite(&n, sizeof(int), 1, fp);
      fwrite(w.data(), 1, n, fp);
    }
  }
}

void PairGNN::read_restart(FILE *fp)
{
  // proc 0 reads, every rank gets the words
  std::vector<char> bytes;
  if (comm->me == 0) {
    int ncalls = 0;
    utils::sfread(FLERR, &ncalls, sizeof(int), 1, fp, nullptr, error);
    std::string packed;
    auto put = [&](int v) { packed.append((const char *) &v, sizeof(int)); };
    put(ncalls);
    for (int c = 0; c < ncalls; c++) {
      int nwords = 0;
      utils::sfread(FLERR, &nwords, sizeof(int), 1, fp, nullptr, error);
      put(nwords);
      for (int w = 0; w < nwords; w++) {
        int n = 0;
        utils::sfread(FLERR, &n, sizeof(int), 1, fp, nullptr, error);
        if (n < 0 || n > (1 << 20)) error->one(FLERR, "Pair gnn read_restart: corrupt restart file");
        std::string word(n, '\0');
        if (n > 0) utils::sfread(FLERR, &word[0], 1, n, fp, nullptr, error);
        put(n);
        packed += word;
      }
    }
    bytes.assign(packed.begin(), packed.end());
  }
  int nbytes = (int) bytes.size();
  MPI_Bcast(&nbytes, 1, MPI_INT, 0, world);
  bytes.resize(nbytes);
  MPI_Bcast(bytes.data(), nbytes, MPI_CHAR, 0, world);

  size_t at = 0;
  auto get = [&]() {
    int v;
    std::memcpy(&v, bytes.data() + at, sizeof(int));
    at += sizeof(int);
    return v;
  };
  std::vector<std::vector<std::string>> calls(get());
  for (auto &call : calls) {
    call.resize(get());
    for (auto &w : call) {
      const int n = get();
      w.assign(bytes.data() + at, n);
      at += n;
    }
  }
  // replay them in order, as the deck gave them; a file that recorded what settings() did to
  // the coefficients (its first call "pair_gnn_calls 2") replays that too, and settings() then
  // leaves them alone (older files: settings() does it again)
  restoring = !calls.empty() && calls[0].size() == 2 && calls[0][0] == "pair_gnn_calls" && calls[0][1] == "2";
  for (size_t c = restoring ? 1 : 0; c < calls.size(); c++) {
    auto &call = calls[c];
    std::vector<char *> argv;
    for (size_t k = 1; k < call.size(); k++) argv.push_back(&call[k][0]);
    if (call[0] == "pair_style") {
      settings((int) argv.size(), argv.data());
    } else if (call[0] == "pair_coeff_default") {
      coeff_default(std::vector<std::string>(call.begin() + 1, call.end()));
    } else if (call[0] == "pair_unset") {
      if (call.size() != 3) error->all(FLERR, "Pair gnn read_restart: corrupt restart file");
      unset_pair(utils::inumeric(FLERR, call[1], false, lmp), utils::inumeric(FLERR, call[2], false, lmp));
      restart_calls.push_back(call);
    } else {
      coeff((int) argv.size(), argv.data());
    }
  }
  restoring = false;
  if (comm->me == 0)
    utils::logmesg(lmp, "pair gnn: restored from the restart file ({} pair_style and pair_coeff calls)\n",
                   calls.size());
}

/* ----------------------------------------------------------------------
   one pair for compute pair/local: fforce = F_ntot/r, svector = p1 ... p15
------------------------------------------------------------------------- */

double PairGNN::single(int i, int j, int /*itype*/, int /*jtype*/, double /*rsq*/,
                       double /*factor_coul*/, double factor_lj, double &fforce)
{
  GnnAtoms atoms;
  GnnNeighList nl;
  fill_inputs(atoms, nl);
  int rc = gnn_single(handle, &atoms, &nl, i, j, factor_lj, update->dt, &fforce, svector);
  if (rc != GNN_OK) error->one(FLERR, "Pair gnn single: {}", gnn_last_error(handle));
  return 0.0;
}

/* ---------------------------------------------------------------------- */

void PairGNN::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  // A neighbour build resets neighbor->ago to 0 and only the next step's decide() raises it,
  // so ago == 0 here means the list may have changed since the last call (neighbor->ncalls is
  // no build identifier: every run's setup resets it to 0).
  // With contact history, fix gnn/history counts the builds (it runs after each one, before
  // this call).
  if (neighbor->ago == 0 && !(fix_history && history_len > 0)) list_generation++;

  if (fix_rigid && neighbor->ago == 0) {
    int tmp;
    int *body = (int *) fix_rigid->extract("body", tmp);
    auto mass_body = (double *) fix_rigid->extract("masstotal", tmp);
    if (atom->nmax > nmax) {
      memory->destroy(mass_rigid);
      nmax = atom->nmax;
      memory->create(mass_rigid, nmax, "pair:mass_rigid");
    }
    for (int i = 0; i < atom->nlocal; i++)
      mass_rigid[i] = (body[i] >= 0) ? mass_body[body[i]] : 0.0;
    comm->forward_comm(this);
  }

  GnnAtoms atoms;
  GnnNeighList nl;
  fill_inputs(atoms, nl);
  const bool have = atoms.nall > 0;

  GnnStep step;
  step.dt = update->dt;
  step.history_update = update->setupflag == 0;
  step.newton_pair = force->newton_pair;
  for (int k = 0; k < 4; k++) step.special_lj[k] = force->special_lj[k];
  step.vflag_global = vflag_global;
  step.vflag_atom = vflag_atom;
  step.nprocs = comm->nprocs;
  // init_style sized the pass's reverse communication (0: no message-passing model on several ranks)
  const bool exchange = comm_reverse > 0;
  step.comm_ctx = exchange ? this : nullptr;
  step.comm_forward = exchange ? &gnn_plugin_comm_forward : nullptr;
  step.comm_reverse = exchange ? &gnn_plugin_comm_reverse : nullptr;
  step.comm_sum = exchange ? &gnn_plugin_comm_sum : nullptr;

  GnnOutputs out;
  out.f = have ? atom->f[0] : nullptr;
  out.torque = have ? atom->torque[0] : nullptr;
  out.virial = virial;
  out.vatom = (vflag_atom && vatom) ? vatom[0] : nullptr;
  out.heatflow = heat ? atom->heatflow : nullptr;

  GnnStats stats;
  int rc = gnn_compute(handle, &atoms, &nl, &step, &out, &stats);
  if (rc != GNN_OK) error->one(FLERR, "Pair gnn compute at step {}: {}", update->ntimestep, gnn_last_error(handle));
  history_bytes = (double) stats.history_bytes;
  if (vflag_fdotr) virial_fdotr_compute();

  // compute pair sums pvector over the ranks: the counts are summed as they are, while the
  // fractions, the shadow mean and maximum are made here from the counts of all ranks, and rank
  // 0 alone holds them (the other ranks hold 0), so that the sum is the value of the whole run.
  // A contact listed twice with newton off is counted once by the library.
  // the implicit step's solve (implicit yes): iterations and the relative residual reached,
  // the same on every rank (its dot products are global), so rank 0 alone holds them
  const double implicit_iterations = (double) stats.implicit_iterations;
  const double implicit_residual = stats.implicit_residual;
  if (!learned) {
    pvector[0] = (double) stats.contacts;
    pvector[15] = comm->me == 0 ? implicit_iterations : 0.0;
    pvector[16] = comm->me == 0 ? implicit_residual : 0.0;
    return;
  }
  enum { C, FB, ENV, NF, COUL, BIG, SHADOW_SUM, TIME, BLENDED, BLEND_WORK, LEARNED_WORK, SLIP, N };
  double mine[N], all[N];
  mine[C] = (double) stats.contacts;
  mine[FB] = (double) stats.fallback;
  mine[ENV] = (double) stats.outside_envelope;
  mine[NF] = (double) stats.non_finite;
  mine[COUL] = (double) stats.coulomb;
  mine[BIG] = (double) stats.too_large;
  // the shadow mean is over the trusted contacts, contacts - fallback
  mine[SHADOW_SUM] = stats.shadow_mean * (mine[C] - mine[FB]);
  mine[TIME] = stats.inference_seconds;
  mine[BLENDED] = (double) stats.blended;
  mine[BLEND_WORK] = stats.blend_work;
  mine[LEARNED_WORK] = stats.learned_work;
  mine[SLIP] = (double) stats.slipping;
  double shadow_max = stats.shadow_max;
  if (comm->nprocs > 1) {
    MPI_Allreduce(mine, all, N, MPI_DOUBLE, MPI_SUM, world);
    MPI_Allreduce(&stats.shadow_max, &shadow_max, 1, MPI_DOUBLE, MPI_MAX, world);
  } else {
    for (int k = 0; k < N; k++) all[k] = mine[k];
  }
  const double c = all[C], fb = all[FB];
  total_contacts += c;
  total_fallback += fb;
  total_inference += all[TIME];
  total_blend_work += all[BLEND_WORK];
  total_learned_work += all[LEARNED_WORK];
  for (int k = 0; k < nextra; k++) pvector[k] = 0.0;
  if (comm->me == 0) {
    pvector[0] = c;
    pvector[1] = fb;
    pvector[2] = c > 0.0 ? fb / c : 0.0;
    pvector[3] = total_contacts > 0.0 ? total_fallback / total_contacts : 0.0;
    pvector[4] = all[TIME];
    pvector[5] = total_inference;
    pvector[6] = c - fb > 0.0 ? all[SHADOW_SUM] / (c - fb) : 0.0;
    pvector[7] = shadow_max;
    pvector[8] = all[ENV];
    pvector[9] = all[NF];
    pvector[10] = all[COUL];
    pvector[11] = all[BIG];
    pvector[12] = all[BLENDED];
    pvector[13] = total_blend_work;
    pvector[14] = total_learned_work;
    pvector[15] = implicit_iterations;
    pvector[16] = implicit_residual;
    pvector[17] = all[SLIP];
  }
  if (!warned && c > 0.0 && fb / c > warn_fraction) {
    warned = true;
    if (comm->me == 0)
      error->warning(FLERR, "Pair gnn: {:.1f}% of {} contacts fell back at step {} (envelope {}, "
                            "non-finite {}, Coulomb {}, too large {}: the analytic force, or for a "
                            "coarse-step model the clamped or capped network force); the run is "
                            "leaving what the model was trained on (warned once)",
                     100.0 * fb / c, (long long) c, update->ntimestep, (long long) all[ENV],
                     (long long) all[NF], (long long) all[COUL], (long long) all[BIG]);
  }
}

/* ---------------------------------------------------------------------- */

int PairGNN::pack_forward_comm(int n, int *list, double *buf, int /*pbc_flag*/, int * /*pbc*/)
{
  if (comm_values) {
    const int w = comm_values_width;
    for (int i = 0; i < n; i++) std::memcpy(buf + i * w, comm_values + (size_t) list[i] * w, w * sizeof(double));
    return n * w;
  }
  for (int i = 0; i < n; i++) buf[i] = mass_rigid[list[i]];
  return n;
}

void PairGNN::unpack_forward_comm(int n, int first, double *buf)
{
  if (comm_values) {
    const int w = comm_values_width;
    std::memcpy(comm_values + (size_t) first * w, buf, (size_t) n * w * sizeof(double));
    return;
  }
  for (int i = 0; i < n; i++) mass_rigid[first + i] = buf[i];
}

int PairGNN::pack_reverse_comm(int n, int first, double *buf)
{
  const int w = comm_values_width;
  std::memcpy(buf, comm_values + (size_t) first * w, (size_t) n * w * sizeof(double));
  return n * w;
}

void PairGNN::unpack_reverse_comm(int n, int *list, double *buf)
{
  const int w = comm_values_width;
  for (int i = 0; i < n; i++)
    for (int k = 0; k < w; k++) comm_values[(size_t) list[i] * w + k] += buf[i * w + k];
}

/* ----------------------------------------------------------------------
   a message-passing model's pass on several ranks: forward (owners -> ghosts) or reverse
   (ghosts summed into owners) communication of width values per atom
------------------------------------------------------------------------- */

void PairGNN::communicate_values(double *data, int width, bool reverse)
{
  comm_values = data;
  comm_values_width = width;
  if (reverse)
    comm->reverse_comm(this, width);
  else
    comm->forward_comm(this, width);
  comm_values = nullptr;
  comm_values_width = 0;
}

/* ----------------------------------------------------------------------
   sums n values over the ranks, in place
------------------------------------------------------------------------- */

void PairGNN::sum_values(double *data, int n)
{
  MPI_Allreduce(MPI_IN_PLACE, data, n, MPI_DOUBLE, MPI_SUM, world);
}

/* ---------------------------------------------------------------------- */

double PairGNN::memory_usage()
{
  return (double) nmax * sizeof(double) + history_bytes;
}
