/* ----------------------------------------------------------------------
   demdoe - design-of-experiments optimisation for DEM machine studies
   Addition to LIGGGHTS-PUBLIC 3.8.0 (LAMMPS-derived DEM engine).

   This file is free software: you can redistribute it and/or modify it
   under the terms of the GNU General Public License as published by the
   Free Software Foundation, either version 2 of the License, or (at your
   option) any later version. It is distributed in the hope that it will
   be useful, but WITHOUT ANY WARRANTY; see the GNU General Public License
   (http://www.gnu.org/licenses) for details.

   Counts of intact and broken parallel bonds, for thermo output:
     compute ID all bond/parallel
     c_ID     = broken bonds
     c_ID[1]  = intact, [2] broken, [3] broken in normal mode,
     c_ID[4]  = broken in shear mode, [5] broken because the partner left,
     c_ID[6]  = broken by tearing at a kink, [7] intact but kinked
------------------------------------------------------------------------- */

#ifdef COMPUTE_CLASS

ComputeStyle(bond/parallel,ComputeBondParallel)

#else

#ifndef LMP_COMPUTE_BOND_PARALLEL_H
#define LMP_COMPUTE_BOND_PARALLEL_H

#include "compute.h"

namespace LAMMPS_NS {

class ComputeBondParallel : public Compute {
 public:
  ComputeBondParallel(class LAMMPS *, int &iarg, int, char **);
  ~ComputeBondParallel();
  void init();
  double compute_scalar();
  void compute_vector();

 private:
  class FixBondParallelHistory *fix_hist;
  void count(double *);
};

}

#endif
#endif

/* ERROR/WARNING messages:

E: Compute bond/parallel requires bond_style parallel

The counts come from the bond history that bond_style parallel keeps.

*/
