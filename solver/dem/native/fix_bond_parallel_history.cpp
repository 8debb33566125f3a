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
#include "fix_bond_parallel_history.h"
#include "atom.h"
#include "atom_vec.h"
#include "memory.h"
#include "error.h"

using namespace LAMMPS_NS;

/* ---------------------------------------------------------------------- */

FixBondParallelHistory::FixBondParallelHistory(LAMMPS *lmp, int narg,
                                               char **arg) :
  Fix(lmp, narg, arg),
  nrows(0),
  hist(NULL)
{
  if (narg != 3) error->all(FLERR,"Illegal fix bond/parallel/history command");
  if (!atom->avec->bonds_allow || atom->bond_per_atom < 1)
    error->all(FLERR,"Fix bond/parallel/history requires an atom style with bonds");

  nslot = atom->bond_per_atom;
  nvalues = nslot*BPH_NHIST;

  restart_peratom = 1;
  create_attribute = 1;

  grow_arrays(atom->nmax);
  atom->add_callback(0);
  atom->add_callback(1);
}

/* ---------------------------------------------------------------------- */

FixBondParallelHistory::~FixBondParallelHistory()
{
  atom->delete_callback(id,0);
  atom->delete_callback(id,1);
  memory->destroy(hist);
}

/* ---------------------------------------------------------------------- */

int FixBondParallelHistory::setmask()
{
  return 0;
}

/* ---------------------------------------------------------------------- */

/* ----------------------------------------------------------------------
   new rows start zeroed: read_data add fills rows without set_arrays()
------------------------------------------------------------------------- */

void FixBondParallelHistory::grow_arrays(int nmax)
{
  memory->grow(hist,nmax,nvalues,"bond/parallel/history:hist");
  for (int i = nrows; i < nmax; i++) set_arrays(i);
  if (nmax > nrows) nrows = nmax;
}

/* ---------------------------------------------------------------------- */

/* ----------------------------------------------------------------------
   with delflag, atom i fills the hole of deleted or departed atom j and
   its own row is freed: clear it so that no later atom inherits it
------------------------------------------------------------------------- */

void FixBondParallelHistory::copy_arrays(int i, int j, int delflag)
{
  if (i == j) return;
  memcpy(hist[j],hist[i],nvalues*sizeof(double));
  if (delflag) set_arrays(i);
}

/* ----------------------------------------------------------------------
   new atoms start with no history: the bond forms at its first step
------------------------------------------------------------------------- */

void FixBondParallelHistory::set_arrays(int i)
{
  memset(hist[i],0,nvalues*sizeof(double));
}

/* ---------------------------------------------------------------------- */

int FixBondParallelHistory::pack_exchange(int i, double *buf)
{
  memcpy(buf,hist[i],nvalues*sizeof(double));
  return nvalues;
}

/* ---------------------------------------------------------------------- */

int FixBondParallelHistory::unpack_exchange(int nlocal, double *buf)
{
  memcpy(hist[nlocal],buf,nvalues*sizeof(double));
  return nvalues;
}

/* ----------------------------------------------------------------------
   restart record: its own length first, as Modify expects, then the
   layout's tag (-BPH_NHIST: a record of a build with another layout,
   whose first value is a bond length >= 0, is refused, not misread)
------------------------------------------------------------------------- */

int FixBondParallelHistory::pack_restart(int i, double *buf)
{
  buf[0] = static_cast<double>(nvalues+2);
  buf[1] = -static_cast<double>(BPH_NHIST);
  memcpy(&buf[2],hist[i],nvalues*sizeof(double));
  return nvalues+2;
}

/* ---------------------------------------------------------------------- */

void FixBondParallelHistory::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;

  int m = 0;
  for (int i = 0; i < nth; i++) m += static_cast<int> (extra[nlocal][m]);
  int nstored = static_cast<int> (extra[nlocal][m]) - 2;
  if (nstored < 0 || extra[nlocal][m+1] != -static_cast<double>(BPH_NHIST))
    error->one(FLERR,"Fix bond/parallel/history: the restart file's bond history has "
               "another layout (written by another build); start from the data file");
  m += 2;

  // a restart written with fewer bond slots per atom fills the first ones
  set_arrays(nlocal);
  int n = nstored < nvalues ? nstored : nvalues;
  for (int k = 0; k < n; k++) hist[nlocal][k] = extra[nlocal][m+k];
}

/* ---------------------------------------------------------------------- */

int FixBondParallelHistory::size_restart(int /*nlocal*/)
{
  return nvalues+2;
}

/* ---------------------------------------------------------------------- */

int FixBondParallelHistory::maxsize_restart()
{
  return nvalues+2;
}

/* ---------------------------------------------------------------------- */

double FixBondParallelHistory::memory_usage()
{
  return static_cast<double>(atom->nmax) * nvalues * sizeof(double);
}
