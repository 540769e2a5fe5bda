/* pair_style gnn: a thin LAMMPS front end. It parses the style's arguments, hands the neighbour
   list and per-atom arrays to the Rust library through its C ABI (lammps_gnn.h), and lets the
   library accumulate forces, torques and virial into LAMMPS's arrays. */

#ifndef LMP_PAIR_GNN_H
#define LMP_PAIR_GNN_H

#include "pair.h"

#include <string>
#include <vector>

struct gnn_handle;
struct GnnAtoms;
struct GnnNeighList;

namespace LAMMPS_NS {

class PairGNN : public Pair {
 public:
  PairGNN(class LAMMPS *);
  ~PairGNN() override;

  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  double single(int, int, int, int, double, double, double, double &) override;
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;

  // a message-passing model's per-atom values during its pass on several ranks (GnnCommFn)
  void communicate_values(double *data, int width, bool reverse);
  void sum_values(double *data, int n);
  double memory_usage() override;
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;

  // the contact history's per-atom side (fix gnn/history): the contacts that hold history, as
  // list entries (i, j) and their values relative to i and to j; false when no list was built
  bool history_export(int nall, std::vector<int> &i, std::vector<int> &j, std::vector<double> &values_ij,
                      std::vector<double> &values_ji);
  // a list was built: the history of its pairs from the per-atom records
  void history_import(int nall, const int *key, const int *nrecords, const double *const *records);

 protected:
  gnn_handle *handle;
  std::string model_file;    // "none": analytic models only
  double cutoff_global;      // -1: from particle radii
  int history_len;           // history values per contact (0: none stored)
  bool heat;                 // some type pair conducts heat: pass temperature and heatflow
  double history_bytes;
  long long list_generation;
  bool learned;              // a model file is loaded
  double warn_fraction;      // warn (once) when this fraction of contacts falls back
  bool warned;
  double dt_warned;          // the timestep of the last stable-limit warning (0: none)
  std::string fallback_warned;  // the last fallback-mismatch warning (given once per text)
  double total_contacts, total_fallback, total_inference, total_blend_work, total_learned_work;    // changes whenever the neighbour list may have been rebuilt

  // particle radii per type, for the neighbour cutoff (as pair granular)
  double *onerad_dynamic, *onerad_frozen, *maxrad_dynamic, *maxrad_frozen;

  // the contact history between list builds lives in a fix (fix gnn/history) that pair gnn
  // creates: a placeholder from the constructor, so that it comes before the deck's fixes (as
  // pair granular's), replaced at init when the models keep history
  std::string fix_history_id;
  class FixGnnHistory *fix_history;
  bool list_built;    // a neighbour list was built since the style was initialised

  // every pair_style and pair_coeff of this style, in order ("pair_style"/"pair_coeff" and the
  // arguments), for restart files: read_restart replays them
  std::vector<std::vector<std::string>> restart_calls;
  bool replaying;    // settings()/coeff() called by read_restart, or coeff() by settings()
  // the type pairs (i <= j, index i * (ntypes + 1) + j) whose coefficients a pair_coeff command
  // gave (a deck's or a restart's), which a later pair_style gnn MODEL keeps; the others take the
  // model file's law
  std::vector<char> deck_coeff;
  bool model_default;    // coeff() called by settings() with the model file's law
  // read_restart replays a restart file that recorded what settings() did to the coefficients
  // (the model file's law per pair, the pairs left to mixing): settings() then does nothing of
  // its own to them
  bool restoring;
  char &deck_coeff_of(int i, int j);    // deck_coeff's entry of pair (i, j), i <= j
  void coeff_default(std::vector<std::string> words);
  void unset_pair(int i, int j);

  // what pack/unpack_*_comm carry: the rigid-body masses, or a pass's values (width per atom)
  double *comm_values;
  int comm_values_width;

  int freeze_group_bit;
  class Fix *fix_rigid;
  double *mass_rigid;
  int nmax;

  void allocate();
  void fill_inputs(GnnAtoms &, GnnNeighList &);
  void fill_list(GnnNeighList &);
  void record_call(const char *, int, char **);
  void check(int rc, const char *what);
  void check_timestep();
  double contact_range(int, int);
};

}    // namespace LAMMPS_NS

#endif
