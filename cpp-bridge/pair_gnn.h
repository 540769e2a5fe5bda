/* pair_style gnn: a thin LAMMPS front end. It parses the style's arguments, hands the neighbour
   list and per-atom arrays to the Rust library through its C ABI (lammps_gnn.h), and lets the
   library accumulate forces, torques and virial into LAMMPS's arrays. */

#ifndef LMP_PAIR_GNN_H
#define LMP_PAIR_GNN_H

#include "pair.h"

#include <string>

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
  double memory_usage() override;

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
  double total_contacts, total_fallback, total_inference;    // changes whenever the neighbour list may have been rebuilt

  // particle radii per type, for the neighbour cutoff (as pair granular)
  double *onerad_dynamic, *onerad_frozen, *maxrad_dynamic, *maxrad_frozen;

  int freeze_group_bit;
  class Fix *fix_rigid;
  double *mass_rigid;
  int nmax;

  void allocate();
  void fill_inputs(GnnAtoms &, GnnNeighList &);
  void check(int rc, const char *what);
  void check_timestep();
};

}    // namespace LAMMPS_NS

#endif
