/* ----------------------------------------------------------------------
   demdoe - design-of-experiments optimisation for DEM machine studies
   Addition to LIGGGHTS-PUBLIC 3.8.0 (LAMMPS-derived DEM engine).

   This file is free software: you can redistribute it and/or modify it
   under the terms of the GNU General Public License as published by the
   Free Software Foundation, either version 2 of the License, or (at your
   option) any later version. It is distributed in the hope that it will
   be useful, but WITHOUT ANY WARRANTY; see the GNU General Public License
   (http://www.gnu.org/licenses) for details.
------------------------------------------------------------------------- */

#include <string.h>
#include "compute_bond_parallel.h"
#include "fix_bond_parallel_history.h"
#include "bond_parallel.h"
#include "atom.h"
#include "force.h"
#include "modify.h"
#include "update.h"
#include "error.h"

using namespace LAMMPS_NS;

#define NCOUNT 7

/* ---------------------------------------------------------------------- */

ComputeBondParallel::ComputeBondParallel(LAMMPS *lmp, int &iarg, int narg,
                                         char **arg) :
  Compute(lmp, iarg, narg, arg),
  fix_hist(NULL)
{
  if (narg != iarg) error->all(FLERR,"Illegal compute bond/parallel command");
  if (igroup) error->all(FLERR,"Compute bond/parallel must use group all");

  scalar_flag = vector_flag = 1;
  size_vector = NCOUNT;
  extscalar = 1;
  extvector = 1;
  vector = new double[NCOUNT];
}

/* ---------------------------------------------------------------------- */

ComputeBondParallel::~ComputeBondParallel()
{
  delete [] vector;
}

/* ----------------------------------------------------------------------
   the history fix exists once bond_style parallel has been initialised,
   which LAMMPS::init does before it initialises computes
------------------------------------------------------------------------- */

void ComputeBondParallel::init()
{
  if (!force->bond || !force->bond_match("parallel"))
    error->all(FLERR,"Compute bond/parallel requires bond_style parallel");
  int ifix = modify->find_fix("bond_parallel_history");
  if (ifix < 0) error->all(FLERR,"Compute bond/parallel requires bond_style parallel");
  fix_hist = static_cast<FixBondParallelHistory *>(modify->fix[ifix]);
}

/* ----------------------------------------------------------------------
   a bond counts once, with the atom that stores it (newton_bond on);
   broken bonds are the ones with type <= 0, by the mode recorded
------------------------------------------------------------------------- */

void ComputeBondParallel::count(double *all)
{
  double local[NCOUNT] = {0.0,0.0,0.0,0.0,0.0,0.0,0.0};
  int *num_bond = atom->num_bond;
  int **bond_type = atom->bond_type;
  int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++)
    for (int m = 0; m < num_bond[i]; m++) {
      if (bond_type[i][m] > 0) {
        local[0] += 1.0;
        if (fix_hist->slot(i,m)[BPH_KINK] > 0.0) local[6] += 1.0;
        continue;
      }
      local[1] += 1.0;
      int mode = static_cast<int>(fix_hist->slot(i,m)[BPH_STATE]);
      if (mode == BP_NORMAL) local[2] += 1.0;
      else if (mode == BP_SHEAR) local[3] += 1.0;
      else if (mode == BP_PARTNER_MISSING) local[4] += 1.0;
      else if (mode == BP_KINK) local[5] += 1.0;
    }
  MPI_Allreduce(local,all,NCOUNT,MPI_DOUBLE,MPI_SUM,world);
}

/* ---------------------------------------------------------------------- */

double ComputeBondParallel::compute_scalar()
{
  invoked_scalar = update->ntimestep;
  double all[NCOUNT];
  count(all);
  scalar = all[1];
  return scalar;
}

/* ---------------------------------------------------------------------- */

void ComputeBondParallel::compute_vector()
{
  invoked_vector = update->ntimestep;
  count(vector);
}
