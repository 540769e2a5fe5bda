/* fix gnn/history: per-atom storage of pair gnn's contact history between neighbour-list builds.

   pair gnn keeps each contact's history in the library, in slots aligned with its neighbour list.
   Before atoms migrate between ranks, before a restart file is written and at the end of every run,
   this fix asks the library for the contacts that hold history and stores them with their atoms:
   atom i keeps one record per partner j, (key of j, history relative to i), as LAMMPS's fix
   neigh/history does for pair granular. The records move with their atoms (exchange), are written
   to and read from restart files, and after the next list build the library takes them back, pair
   by pair. With newton on, the records of ghost partners are sent to their owners (reverse
   communication).

   A partner is known by the atom ID it had when the records were written, and every atom keeps
   that ID beside its records (forwarded to ghosts after each build). So the history stays with
   the right pairs when delete_atoms (compress yes) or reset_atoms id renumber the atoms between
   runs. pair gnn creates this fix itself (ID GNN_HISTORY); a deck never names it. */

#ifndef LMP_FIX_GNN_HISTORY_H
#define LMP_FIX_GNN_HISTORY_H

#include "fix.h"

#include <vector>

namespace LAMMPS_NS {

class PairGNN;

class FixGnnHistory : public Fix {
 public:
  FixGnnHistory(class LAMMPS *, int, char **);
  ~FixGnnHistory() override;
  int setmask() override;
  void init() override;

  void pre_exchange() override;
  void min_pre_exchange() override { pre_exchange(); }
  void post_run() override { pre_exchange(); }
  void setup_post_neighbor() override { post_neighbor(); }
  void post_neighbor() override;
  void min_post_neighbor() override { post_neighbor(); }

  double memory_usage() override;
  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  int pack_restart(int, double *) override;
  void unpack_restart(int, int) override;
  int size_restart(int) override;
  int maxsize_restart() override;
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  int pack_reverse_comm_size(int, int) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;

  int values_per_contact() const { return dnum; }
  // the pair style that owns the history; set by pair gnn at init
  void attach(PairGNN *p) { pair = p; }

 private:
  PairGNN *pair;
  int dnum;    // history values per contact
  // per atom (owned, and ghosts while records are gathered): records of 1 + dnum values, the
  // partner's key followed by the history relative to this atom
  std::vector<std::vector<double>> rec;
  // per atom: the ID the atom had when its records were written (-1: none written, never a
  // partner's key), forwarded to ghosts after a build
  std::vector<int> key;
  int nlocal_neigh, nall_neigh;    // atom counts of the last list build
  int maxpartner;                  // most records of any owned atom, for the exchange buffers

  void note_maxpartner();
};

}    // namespace LAMMPS_NS

#endif
