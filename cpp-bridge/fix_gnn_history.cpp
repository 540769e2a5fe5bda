/* fix gnn/history: see fix_gnn_history.h. */

#include "fix_gnn_history.h"

#include "pair_gnn.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "utils.h"

#include <algorithm>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

/* ----------------------------------------------------------------------
   fix ID group gnn/history DNUM   (created by pair gnn)
------------------------------------------------------------------------- */

FixGnnHistory::FixGnnHistory(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), pair(nullptr), dnum(0), nlocal_neigh(0), nall_neigh(0), maxpartner(0)
{
  if (narg != 4) error->all(FLERR, "Illegal fix gnn/history command: pair gnn creates it itself");
  dnum = utils::inumeric(FLERR, arg[3], false, lmp);
  if (dnum < 1) error->all(FLERR, "Illegal fix gnn/history command: {} history values per contact", dnum);

  restart_peratom = 1;
  create_attribute = 1;
  maxexchange_dynamic = 1;
  comm_forward = 1;    // the keys of ghost atoms

  grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
  note_maxpartner();
}

FixGnnHistory::~FixGnnHistory()
{
  if (copymode) return;
  atom->delete_callback(id, Atom::GROW);
  atom->delete_callback(id, Atom::RESTART);
}

int FixGnnHistory::setmask()
{
  return PRE_EXCHANGE | MIN_PRE_EXCHANGE | POST_NEIGHBOR | MIN_POST_NEIGHBOR | POST_RUN;
}

void FixGnnHistory::init()
{
  if (!atom->tag_enable) error->all(FLERR, "Pair gnn contact history requires atom IDs");
  if (!pair) error->all(FLERR, "Fix gnn/history is created and used by pair gnn; it cannot be used on its own");
  // a fix that migrates atoms in its pre_exchange (fix balance) before this one would move them
  // away from the list entries whose history this one stores: pair gnn must come first, as pair
  // granular must
  for (const auto &f : modify->get_fix_list()) {
    if (f == this) break;
    if (f->pre_exchange_migrate)
      error->all(FLERR, "Pair gnn with contact history must be defined before fix {} {}, which migrates atoms "
                        "in pre_exchange: give pair_style gnn before that fix", f->id, f->style);
  }
}

/* ----------------------------------------------------------------------
   library slots -> per-atom records, before atoms migrate, before a restart file is written
   (LAMMPS re-neighbours on those steps) and at the end of a run. Only the atoms of the last
   build are touched: other fixes may have added atoms at this pre_exchange.
------------------------------------------------------------------------- */

void FixGnnHistory::pre_exchange()
{
  if (!pair) return;
  std::vector<int> ci, cj;
  std::vector<double> vij, vji;
  if (!pair->history_export(nall_neigh, ci, cj, vij, vji)) return;    // no list built yet

  if ((int) rec.size() < nall_neigh) rec.resize(nall_neigh);
  for (int k = 0; k < nall_neigh; k++) rec[k].clear();
  const int newton = force->newton_pair;
  const tagint *tag = atom->tag;
  for (size_t c = 0; c < ci.size(); c++) {
    const int i = ci[c], j = cj[c];
    auto &ri = rec[i];
    ri.push_back((double) tag[j]);
    ri.insert(ri.end(), vij.begin() + c * dnum, vij.begin() + (c + 1) * dnum);
    // with newton off, a ghost partner's owner lists the pair itself and keeps its own record
    if (newton || j < nlocal_neigh) {
      auto &rj = rec[j];
      rj.push_back((double) tag[i]);
      rj.insert(rj.end(), vji.begin() + c * dnum, vji.begin() + (c + 1) * dnum);
    }
  }
  // the records of ghost partners go to their owners
  if (newton) comm->reverse_comm_variable(this);
  for (int k = nlocal_neigh; k < nall_neigh; k++) rec[k].clear();
  for (int k = 0; k < nlocal_neigh; k++) key[k] = tag[k];
  note_maxpartner();
}

/* ----------------------------------------------------------------------
   per-atom records -> library slots of the list just built
------------------------------------------------------------------------- */

void FixGnnHistory::post_neighbor()
{
  const int nlocal = atom->nlocal;
  nlocal_neigh = nlocal;
  nall_neigh = nlocal + atom->nghost;
  if ((int) rec.size() < nall_neigh) grow_arrays(nall_neigh);
  for (int k = nlocal; k < nall_neigh; k++) rec[k].clear();
  comm->forward_comm(this);
  if (!pair) return;

  std::vector<int> nrec(nlocal);
  std::vector<const double *> ptr(nlocal);
  for (int k = 0; k < nlocal; k++) {
    nrec[k] = (int) (rec[k].size() / (dnum + 1));
    ptr[k] = rec[k].empty() ? nullptr : rec[k].data();
  }
  pair->history_import(nall_neigh, key.data(), nrec.data(), ptr.data());
}

void FixGnnHistory::note_maxpartner()
{
  int most = 0;
  for (int k = 0; k < atom->nlocal && k < (int) rec.size(); k++)
    most = std::max(most, (int) (rec[k].size() / (dnum + 1)));
  maxpartner = std::max(maxpartner, most);
  maxexchange = (dnum + 1) * maxpartner + 2;
}

/* ---------------------------------------------------------------------- */

double FixGnnHistory::memory_usage()
{
  double bytes = (double) key.capacity() * sizeof(int) + (double) rec.capacity() * sizeof(rec[0]);
  for (const auto &r : rec) bytes += (double) r.capacity() * sizeof(double);
  return bytes;
}

void FixGnnHistory::grow_arrays(int nmax)
{
  if ((int) rec.size() < nmax) rec.resize(nmax);
  if ((int) key.size() < nmax) key.resize(nmax, -1);
}

void FixGnnHistory::copy_arrays(int i, int j, int /*delflag*/)
{
  rec[j] = rec[i];
  key[j] = key[i];
}

void FixGnnHistory::set_arrays(int i)
{
  rec[i].clear();
  key[i] = -1;
}

/* ----------------------------------------------------------------------
   an atom's records: key, count, then count x (1 + dnum) values
------------------------------------------------------------------------- */

int FixGnnHistory::pack_exchange(int i, double *buf)
{
  int m = 0;
  buf[m++] = key[i];
  buf[m++] = (double) (rec[i].size() / (dnum + 1));
  std::copy(rec[i].begin(), rec[i].end(), buf + m);
  return m + (int) rec[i].size();
}

int FixGnnHistory::unpack_exchange(int nlocal, double *buf)
{
  if ((int) rec.size() <= nlocal) grow_arrays(nlocal + 1);
  int m = 0;
  key[nlocal] = (int) buf[m++];
  const int n = (int) buf[m++] * (dnum + 1);
  rec[nlocal].assign(buf + m, buf + m + n);
  maxpartner = std::max(maxpartner, n / (dnum + 1));
  return m + n;
}

/* ----------------------------------------------------------------------
   restart: size, dnum, key, count, records (records of another dnum are dropped on reading)
------------------------------------------------------------------------- */

int FixGnnHistory::pack_restart(int i, double *buf)
{
  int m = 1;
  buf[m++] = dnum;
  buf[m++] = key[i];
  buf[m++] = (double) (rec[i].size() / (dnum + 1));
  std::copy(rec[i].begin(), rec[i].end(), buf + m);
  m += (int) rec[i].size();
  buf[0] = m;
  return m;
}

void FixGnnHistory::unpack_restart(int nlocal, int nth)
{
  if ((int) rec.size() <= nlocal) grow_arrays(nlocal + 1);
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += (int) extra[nlocal][m];
  m++;
  const int stored_dnum = (int) extra[nlocal][m++];
  key[nlocal] = (int) extra[nlocal][m++];
  const int n = (int) extra[nlocal][m++] * (stored_dnum + 1);
  if (stored_dnum == dnum) {
    rec[nlocal].assign(extra[nlocal] + m, extra[nlocal] + m + n);
    maxpartner = std::max(maxpartner, n / (dnum + 1));
  } else {
    rec[nlocal].clear();
  }
}

int FixGnnHistory::size_restart(int nlocal)
{
  return 4 + (int) rec[nlocal].size();
}

int FixGnnHistory::maxsize_restart()
{
  note_maxpartner();
  int all = 0;
  MPI_Allreduce(&maxpartner, &all, 1, MPI_INT, MPI_MAX, world);
  return 4 + (dnum + 1) * all;
}

/* ----------------------------------------------------------------------
   forward: the keys of ghost atoms
------------------------------------------------------------------------- */

int FixGnnHistory::pack_forward_comm(int n, int *list, double *buf, int /*pbc_flag*/, int * /*pbc*/)
{
  for (int k = 0; k < n; k++) buf[k] = key[list[k]];
  return n;
}

void FixGnnHistory::unpack_forward_comm(int n, int first, double *buf)
{
  for (int k = 0; k < n; k++) key[first + k] = (int) buf[k];
}

/* ----------------------------------------------------------------------
   reverse: the records gathered on ghost atoms, appended to their owners'
------------------------------------------------------------------------- */

int FixGnnHistory::pack_reverse_comm_size(int n, int first)
{
  int m = 0;
  for (int k = first; k < first + n; k++) m += 1 + (int) rec[k].size();
  return m;
}

int FixGnnHistory::pack_reverse_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int k = first; k < first + n; k++) {
    buf[m++] = (double) (rec[k].size() / (dnum + 1));
    std::copy(rec[k].begin(), rec[k].end(), buf + m);
    m += (int) rec[k].size();
  }
  return m;
}

void FixGnnHistory::unpack_reverse_comm(int n, int *list, double *buf)
{
  int m = 0;
  for (int k = 0; k < n; k++) {
    const int len = (int) buf[m++] * (dnum + 1);
    auto &r = rec[list[k]];
    r.insert(r.end(), buf + m, buf + m + len);
    m += len;
  }
}
