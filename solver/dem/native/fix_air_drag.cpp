/* ----------------------------------------------------------------------
   demdoe - design-of-experiments optimisation for DEM machine studies
   Addition to LIGGGHTS-PUBLIC 3.8.0 (LAMMPS-derived DEM engine).

   This file is free software: you can redistribute it and/or modify it
   under the terms of the GNU General Public License as published by the
   Free Software Foundation, either version 2 of the License, or (at your
   option) any later version. It is distributed in the hope that it will
   be useful, but WITHOUT ANY WARRANTY; see the GNU General Public License
   (http://www.gnu.org/licenses) for details.

   fix ID group air/drag C [updraft U R XA ZA]

   F = c |w| w on each sphere of the group, w = u - v the air's velocity
   relative to the sphere's (c = 1/2 rho Cd A, the sphere's share of the
   straw's frontal area). u = 0 (still air), except with `updraft` under
   the rotor: where |x - XA| < R and z lies below the tip circle of radius
   R about the axis (x = XA, z = ZA, along y), u = (0, 0, U).

   Why a fix of our own: the same force as atom-style variables and fix
   addforce, evaluated by the variable parser for every atom of the box
   every step, doubled the wall time of a bench device run.
------------------------------------------------------------------------- */

#include <cmath>
#include <stdlib.h>
#include <string.h>
#include "fix_air_drag.h"
#include "atom.h"
#include "force.h"
#include "update.h"
#include "error.h"

using namespace LAMMPS_NS;
using namespace FixConst;

/* ---------------------------------------------------------------------- */

FixAirDrag::FixAirDrag(LAMMPS *lmp, int narg, char **arg) :
  Fix(lmp, narg, arg),
  updraft(0.0), radius(0.0), axis_x(0.0), axis_z(0.0), total_summed(0)
{
  if (narg != 4 && narg != 9) error->all(FLERR,"Illegal fix air/drag command");
  c = force->numeric(FLERR,arg[3]);
  if (!(c > 0.0)) error->all(FLERR,"Illegal fix air/drag command: C must be > 0");
  if (narg == 9) {
    if (strcmp(arg[4],"updraft") != 0) error->all(FLERR,"Illegal fix air/drag command");
    updraft = force->numeric(FLERR,arg[5]);
    radius = force->numeric(FLERR,arg[6]);
    axis_x = force->numeric(FLERR,arg[7]);
    axis_z = force->numeric(FLERR,arg[8]);
    if (!(updraft >= 0.0) || !(radius > 0.0))
      error->all(FLERR,"Illegal fix air/drag command: updraft U >= 0 and R > 0");
  }
  vector_flag = 1;
  size_vector = 3;
  global_freq = 1;
  extvector = 1;
  total[0] = total[1] = total[2] = 0.0;
}

/* ---------------------------------------------------------------------- */

int FixAirDrag::setmask()
{
  return POST_FORCE;
}

/* ---------------------------------------------------------------------- */

void FixAirDrag::setup(int vflag)
{
  post_force(vflag);
}

/* ---------------------------------------------------------------------- */

void FixAirDrag::post_force(int /*vflag*/)
{
  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  const int *mask = atom->mask;
  const int nlocal = atom->nlocal;
  const double r2 = radius*radius;
  double sum[3] = {0.0,0.0,0.0};

  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    double uz = 0.0;
    if (updraft > 0.0) {
      const double dx = x[i][0] - axis_x;
      if (dx*dx < r2 && x[i][2] < axis_z - sqrt(r2 - dx*dx)) uz = updraft;
    }
    const double w[3] = {-v[i][0], -v[i][1], uz - v[i][2]};
    const double cw = c*sqrt(w[0]*w[0] + w[1]*w[1] + w[2]*w[2]);
    for (int k = 0; k < 3; k++) {
      f[i][k] += cw*w[k];
      sum[k] += cw*w[k];
    }
  }
  for (int k = 0; k < 3; k++) total[k] = sum[k];
  total_summed = 0;
}

/* ----------------------------------------------------------------------
   the drag on the whole group this step, N (component n)
------------------------------------------------------------------------- */

double FixAirDrag::compute_vector(int n)
{
  if (!total_summed) {
    MPI_Allreduce(total,total_all,3,MPI_DOUBLE,MPI_SUM,world);
    total_summed = 1;
  }
  return total_all[n];
}
