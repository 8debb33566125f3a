/* ----------------------------------------------------------------------
   demdoe - design-of-experiments optimisation for DEM machine studies
   Addition to LIGGGHTS-PUBLIC 3.8.0 (LAMMPS-derived DEM engine).

   This file is free software: you can redistribute it and/or modify it
   under the terms of the GNU General Public License as published by the
   Free Software Foundation, either version 2 of the License, or (at your
   option) any later version. It is distributed in the hope that it will
   be useful, but WITHOUT ANY WARRANTY; see the GNU General Public License
   (http://www.gnu.org/licenses) for details.

   Per-bond history of bond_style parallel, stored per atom and bond slot.
------------------------------------------------------------------------- */

#ifdef FIX_CLASS

FixStyle(bond/parallel/history,FixBondParallelHistory)

#else

#ifndef LMP_FIX_BOND_PARALLEL_HISTORY_H
#define LMP_FIX_BOND_PARALLEL_HISTORY_H

#include "fix.h"

namespace LAMMPS_NS {

// layout of one bond's history: NHIST doubles per bond slot
// (the first 8 values are what a step reads and writes: the four-bond
// blocks move them as two 4 x 4 transposes)
enum {BPH_R0 = 0,        // bond length at formation, 0 = not yet formed
      BPH_FT = 1,        // accumulated shear force vector (3)
      BPH_MB = 4,        // accumulated bending moment vector (3)
      BPH_TWIST = 7,     // accumulated twisting moment about the axis, signed
      BPH_STATE = 8,     // 0 intact, else BondParallel break mode
      BPH_KINK = 9,      // rotation accumulated past the kink moment, rad
      BPH_NHIST = 10};

// The history lives with the atom that stores the bond (newton_bond on:
// exactly one atom per bond), slot m of atom i for bond m of atom i.
// Being a per-atom fix array it migrates with the atom across procs
// (pack/unpack_exchange), follows atom sorting (copy_arrays) and is
// written to and read back from restart files (pack/unpack_restart),
// which atom_style hybrid granular bond alone would not do.

class FixBondParallelHistory : public Fix {
 public:
  FixBondParallelHistory(class LAMMPS *, int, char **);
  ~FixBondParallelHistory();
  int setmask();

  void grow_arrays(int);
  void copy_arrays(int, int, int);
  void set_arrays(int);
  int pack_exchange(int, double *);
  int unpack_exchange(int, double *);
  int pack_restart(int, double *);
  void unpack_restart(int, int);
  int size_restart(int);
  int maxsize_restart();
  double memory_usage();

  // history of bond slot m of local atom i
  inline double *slot(int i, int m) { return hist[i] + m*BPH_NHIST; }
  // the row pointers behind slot(): slot(i,m) is rows()[i] + m*BPH_NHIST (for a
  // loop that keeps them in a local across many bonds)
  inline double **rows() { return hist; }
  int slots() const { return nslot; }

 private:
  int nslot;        // bond slots per atom (atom->bond_per_atom at creation)
  int nvalues;      // nslot * BPH_NHIST
  int nrows;        // rows allocated so far (and zeroed when allocated)
  double **hist;
};

}

#endif
#endif

/* ERROR/WARNING messages:

E: Fix bond/parallel/history requires an atom style with bonds

The bond history is kept per bond slot; use atom_style hybrid granular bond.

E: Fix bond/parallel/history: the restart file's bond history has another layout (written by another build); start from the data file

Each restart record carries the layout of its bond history; a build that
stores it otherwise cannot read it.

*/
