/* ----------------------------------------------------------------------
   demdoe - design-of-experiments optimisation for DEM machine studies
   Addition to LIGGGHTS-PUBLIC 3.8.0 (LAMMPS-derived DEM engine).

   This file is free software: you can redistribute it and/or modify it
   under the terms of the GNU General Public License as published by the
   Free Software Foundation, either version 2 of the License, or (at your
   option) any later version. It is distributed in the hope that it will
   be useful, but WITHOUT ANY WARRANTY; see the GNU General Public License
   (http://www.gnu.org/licenses) for details.

   Parallel bond (Potyondy & Cundall 2004; EDEM Bonding V2):
     Fn  = kn A (r - r0)                 normal, from length at formation
     dFt = kt A vt dt                    shear, accumulated
     dMn = kt J wn dt                    twisting, accumulated
     dMt = kn (J/2) wt dt                bending, accumulated
   with A = pi R_B^2, J = pi R_B^4 / 2. The bond breaks when
     sigma_max < Fn/A + 2 |Mt| R_B / J   (mode normal)  or
     tau_max   < |Ft|/A + 2 |Mn| R_B / J (mode shear).
   A broken bond gets a negative type, so neighbor skips it for good.

   Optional kink (bond_coeff ... kink M THETA): a hollow straw does not
   bend elastically up to its wall's strength; it ovalises and kinks
   (Brazier) at a bending moment M well below that. A chain of spheres
   keeps its section round, so the kink is put into the bond: the bending
   moment is capped at M (elastic predictor, radial return; the rotation
   beyond it accumulates as the hinge's rotation), and the kinked wall
   tears (mode kink) once that rotation reaches THETA. With kink_residual
   RHO < 1 the kink softens, as a real one does: the cap falls linearly
   with the hinge's rotation, from M to RHO M at THETA. The return is
   exact for the linear cap: the step's hinge rotation d solves
   trial - (kn J/2) d = cap(theta + d), so d = (trial - cap) / (kn J/2 -
   M (1 - RHO) / THETA). Where the cap falls faster than the bond unloads
   (that denominator <= 0: snap-back, no equilibrium on the softening
   branch) the hinge folds at once and tears. RHO 1 (the default) is a
   plateau.
------------------------------------------------------------------------- */

#include <cmath>
#include <stdlib.h>
#include <string.h>
#include "bond_parallel.h"
#include "fix_bond_parallel_history.h"
#include "atom.h"
#include "atom_vec.h"
#include "neighbor.h"
#include "domain.h"
#include "comm.h"
#include "force.h"
#include "modify.h"
#include "update.h"
#include "memory.h"
#include "error.h"
#if BP_DISPATCH
#include <immintrin.h>
#endif

using namespace LAMMPS_NS;

// (the -Wpsabi note on 32-byte vector arguments concerns calls between
// objects; these helpers are always inlined)
#pragma GCC diagnostic ignored "-Wpsabi"
typedef double v4d __attribute__((vector_size(32)));
typedef long v4l __attribute__((vector_size(32)));

struct BondParallel::BlockConst {
  v4d knA,ktA,ktJ,knJ2,invA,kRJ,kRJ2,invA2;   // TypeConst's, kRJ2 = kRJ*kRJ,
                                              // invA2 = invA*invA
  v4d smax,tmax;                        // strengths
  v4d mi,mj,ri,rj,cn,ct,ctw,cb;         // the damping cache
};

static inline v4d splat(double a)
{
  return (v4d) {a,a,a,a};
}


#define HIST_FIX_ID "bond_parallel_history"

static const char *mode_name[] = {"intact","normal","shear","partner_missing",
                                   "kink"};

/* ---------------------------------------------------------------------- */

/* ----------------------------------------------------------------------
   fused multiply-adds, written out: a*b + c (mad), c - a*b (nmad) and
   a*b - p (msub), each rounded once. Why explicit: fewer instructions
   and shorter dependency chains in the bond loop, while the file is
   still compiled without contraction, so the scalar loop and the
   four-bond blocks (the same calls on doubles and on four lanes, vmad
   and so on) give the same bits, and so does any CPU: an FMA is
   exactly rounded by IEEE 754, in hardware (compute_list_v3) or in
   libm's fma (the loop for a CPU without FMA).
------------------------------------------------------------------------- */

static inline double mad(double a, double b, double c) { return __builtin_fma(a,b,c); }
static inline double nmad(double a, double b, double c) { return __builtin_fma(-a,b,c); }
static inline double msub(double a, double b, double p) { return __builtin_fma(a,b,-p); }

static inline double dot3(const double *a, const double *b)
{
  return mad(a[2],b[2],mad(a[1],b[1],a[0]*b[0]));
}

static inline void cross3(const double *a, const double *b, double *c)
{
  c[0] = msub(a[1],b[2],a[2]*b[1]);
  c[1] = msub(a[2],b[0],a[0]*b[2]);
  c[2] = msub(a[0],b[1],a[1]*b[0]);
}

/* ----------------------------------------------------------------------
   keep a stored vector perpendicular to the new bond axis n: project out
   the axial part, restore the magnitude (the bond turned, it did not
   unload), then turn it with the pair's mean spin about n over dt
   (c, s = cos and sin of that angle, the same for all vectors of the
   bond). inv2 = 1/|v|^2 (0 for v = 0), computed early. With
   p = vn^2/|v|^2 the magnitude ratio is |v|/|v_perp| = 1/sqrt(1 - p),
   taken from its series while the axis turned by less than ~1e-3 rad per
   step (any stable time step): within round-off of the quotient of the
   two lengths, without a square root or a division in the chain.
------------------------------------------------------------------------- */

static inline void rotate_perpendicular(double *v, const double *n,
                                        double inv2, double c, double s)
{
  const double vn = dot3(v,n);
  const double p[3] = {nmad(vn,n[0],v[0]), nmad(vn,n[1],v[1]), nmad(vn,n[2],v[2])};
  const double pr = vn*vn*inv2;
  double scale;
  if (pr < 1e-6) scale = mad(pr,mad(0.375,pr,0.5),1.0);
  else {
    const double newmag2 = dot3(p,p);
    if (newmag2*inv2 < 1e-24) {
      v[0] = v[1] = v[2] = 0.0;
      return;
    }
    scale = 1.0/sqrt(newmag2*inv2);
  }
  // (p c + (n x p) s) scale, the scale taken into c and s; with no spin
  // (c, s = 1, 0) that is p scale, and v = 0 stays 0 (inv2 = 0)
  const double cs = c*scale, ss = s*scale;
  double nxp[3];
  cross3(n,p,nxp);
  for (int k = 0; k < 3; k++) v[k] = mad(p[k],cs,nxp[k]*ss);
}

/* ----------------------------------------------------------------------
   the bond's normal and shear stress, sigma = Fn/A + 2 |Mb| R/J and
   tau = |Ft|/A + 2 |twist| R/J, from the magnitudes (one formula for the
   strength check of both loops and for a kink's tear)
------------------------------------------------------------------------- */

static inline void bond_stresses(double A, double J, double R, double Fn,
                                 double mb, double ft, double twist,
                                 double &sigma, double &tau)
{
  sigma = Fn/A + 2.0*mb*R/J;
  tau = ft/A + 2.0*fabs(twist)*R/J;
}

/* ----------------------------------------------------------------------
   slot of atom i's bond of this type to tag jtag, -1 if none: inlined into
   the bond loop (a call per bond and step costs more than the search)
------------------------------------------------------------------------- */

static inline int slot_of(const int *num_bond, int **bond_atom, int **bond_type,
                          int i, int jtag, int type)
{
  for (int m = 0; m < num_bond[i]; m++)
    if (bond_atom[i][m] == jtag && bond_type[i][m] == type) return m;
  return -1;
}

/* ----------------------------------------------------------------------
   cos and sin of the small per-step spin angle: series to within
   round-off of libm for |a| < 1e-3 (next terms a^6/720, a^7/5040)
------------------------------------------------------------------------- */

static inline void small_sincos(double a, double *c, double *s)
{
  if (fabs(a) < 1e-3) {
    double a2 = a*a;
    *c = nmad(a2,nmad(a2,1.0/24.0,0.5),1.0);
    *s = a*nmad(a2,nmad(a2,1.0/120.0,1.0/6.0),1.0);
  } else {
    *c = cos(a);
    *s = sin(a);
  }
}

/* ---------------------------------------------------------------------- */

BondParallel::BondParallel(LAMMPS *lmp) : Bond(lmp)
{
  breakable = 1;
  fix_hist = NULL;
  events_file = NULL;
  events = NULL;
  events_pending = 0;
  kernel = KERNEL_BLOCKS;
#if BP_DISPATCH
  cpu_v3 = __builtin_cpu_supports("x86-64-v3") != 0;
#endif
  kn = kt = sigma_max = tau_max = rb = rb_factor = damp = NULL;
  kink_moment = kink_rotation = kink_soften = NULL;
  tconst = NULL;
  dcache = NULL;
  bconst = NULL;
  slots = NULL;
  blockable = NULL;
  maxslots = 0;
  uses = NULL;
  maxuses = 0;
  slots_ncalls = -1;
  nmissing = maxmissing = 0;
  missing = NULL;
  missing_ncalls = -1;
}

/* ---------------------------------------------------------------------- */

BondParallel::~BondParallel()
{
  if (events) fclose(events);
  delete [] events_file;
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(kn);
    memory->destroy(kt);
    memory->destroy(sigma_max);
    memory->destroy(tau_max);
    memory->destroy(rb);
    memory->destroy(rb_factor);
    memory->destroy(damp);
    memory->destroy(kink_moment);
    memory->destroy(kink_rotation);
    memory->destroy(kink_soften);
  }
  delete [] tconst;
  delete [] dcache;
  delete [] bconst;
  memory->destroy(missing);
  memory->destroy(slots);
  memory->destroy(blockable);
  memory->destroy(uses);
}

/* ----------------------------------------------------------------------
   bond_style parallel [events FILE] [kernel blocks|scalar|baseline]
   (kernel scalar: one bond at a time, the reference the four-bond blocks
   are tested against; baseline: the loop for any CPU, even on x86-64-v3;
   all three give the same result, bit for bit)
------------------------------------------------------------------------- */

void BondParallel::settings(int narg, char **arg)
{
  int iarg = 0;
  while (iarg < narg) {
    if (strcmp(arg[iarg],"events") == 0) {
      if (iarg+2 > narg) error->all(FLERR,"Illegal bond_style parallel command");
      delete [] events_file;
      events_file = new char[strlen(arg[iarg+1])+1];
      strcpy(events_file,arg[iarg+1]);
      iarg += 2;
    } else if (strcmp(arg[iarg],"kernel") == 0) {
      if (iarg+2 > narg) error->all(FLERR,"Illegal bond_style parallel command");
      if (strcmp(arg[iarg+1],"blocks") == 0) kernel = KERNEL_BLOCKS;
      else if (strcmp(arg[iarg+1],"scalar") == 0) kernel = KERNEL_SCALAR;
      else if (strcmp(arg[iarg+1],"baseline") == 0) kernel = KERNEL_BASELINE;
      else error->all(FLERR,"Illegal bond_style parallel command");
      iarg += 2;
    } else error->all(FLERR,"Illegal bond_style parallel command");
  }
}

/* ---------------------------------------------------------------------- */

void BondParallel::allocate()
{
  allocated = 1;
  int n = atom->nbondtypes;

  memory->create(kn,n+1,"bond:kn");
  memory->create(kt,n+1,"bond:kt");
  memory->create(sigma_max,n+1,"bond:sigma_max");
  memory->create(tau_max,n+1,"bond:tau_max");
  memory->create(rb,n+1,"bond:rb");
  memory->create(rb_factor,n+1,"bond:rb_factor");
  memory->create(damp,n+1,"bond:damp");
  memory->create(kink_moment,n+1,"bond:kink_moment");
  memory->create(kink_rotation,n+1,"bond:kink_rotation");
  memory->create(kink_soften,n+1,"bond:kink_soften");

  memory->create(setflag,n+1,"bond:setflag");
  for (int i = 1; i <= n; i++) setflag[i] = 0;

  delete [] tconst;
  delete [] dcache;
  delete [] bconst;
  tconst = new TypeConst[n+1];
  dcache = new DampCache[n+1];
  bconst = new BlockConst[n+1];
  derive_type_constants();
}

/* ----------------------------------------------------------------------
   products of the coefficients, in the order compute() used to form
   them (kt*A*v*dt is (kt*A)*v*dt), so forces stay bit-identical; the
   damping cache is emptied (a mass of -1 never matches)
------------------------------------------------------------------------- */

void BondParallel::type_constants(int type, double R, TypeConst &t) const
{
  t.R = R;
  t.A = M_PI*R*R;
  t.J = 0.5*M_PI*R*R*R*R;
  t.knA = kn[type]*t.A;
  t.ktA = kt[type]*t.A;
  t.ktJ = kt[type]*t.J;
  t.knJ2 = 0.5*kn[type]*t.J;
  t.invA = 1.0/t.A;
  t.kRJ = 2.0*R/t.J;
}

void BondParallel::derive_type_constants()
{
  if (!tconst) return;
  for (int i = 1; i <= atom->nbondtypes; i++) {
    if (setflag[i] && rb_factor[i] <= 0.0) type_constants(i,rb[i],tconst[i]);
    else memset(&tconst[i],0,sizeof(TypeConst));
    dcache[i].mi = -1.0;
    refresh_block_const(i);
  }
}

/* the four-lane copies of the constants, for the blocks */

void BondParallel::refresh_block_const(int type)
{
  const TypeConst &tc = tconst[type];
  const DampCache &dc = dcache[type];
  BlockConst &b = bconst[type];
  b.knA = splat(tc.knA); b.ktA = splat(tc.ktA); b.ktJ = splat(tc.ktJ);
  b.knJ2 = splat(tc.knJ2); b.invA = splat(tc.invA); b.kRJ = splat(tc.kRJ);
  b.kRJ2 = splat(tc.kRJ*tc.kRJ);
  b.invA2 = splat(tc.invA*tc.invA);
  b.smax = splat(sigma_max[type]); b.tmax = splat(tau_max[type]);
  b.mi = splat(dc.mi); b.mj = splat(dc.mj); b.ri = splat(dc.ri); b.rj = splat(dc.rj);
  b.cn = splat(dc.cn); b.ct = splat(dc.ct); b.ctw = splat(dc.ctw); b.cb = splat(dc.cb);
}

/* ----------------------------------------------------------------------
   bond_coeff T kn kt sigma_max tau_max radius R|radius_factor L [damp B]
              [kink M THETA] [kink_residual RHO]
------------------------------------------------------------------------- */

void BondParallel::coeff(int narg, char **arg)
{
  if (narg < 7) error->all(FLERR,"Incorrect args for bond coefficients");
  if (!allocated) allocate();

  int ilo,ihi;
  force->bounds(arg[0],atom->nbondtypes,ilo,ihi);

  double kn_one = force->numeric(FLERR,arg[1]);
  double kt_one = force->numeric(FLERR,arg[2]);
  double smax_one = force->numeric(FLERR,arg[3]);
  double tmax_one = force->numeric(FLERR,arg[4]);
  if (kn_one <= 0.0 || kt_one <= 0.0)
    error->all(FLERR,"Bond parallel: kn and kt must be > 0");
  if (smax_one <= 0.0 || tmax_one <= 0.0)
    error->all(FLERR,"Bond parallel: sigma_max and tau_max must be > 0");

  double rb_one = 0.0, factor_one = 0.0, damp_one = 0.0;
  double kink_m_one = 0.0, kink_rot_one = 0.0, residual_one = 1.0;
  int iarg = 5;
  while (iarg < narg) {
    if (strcmp(arg[iarg],"kink") == 0) {
      if (iarg+3 > narg) error->all(FLERR,"Incorrect args for bond coefficients");
      kink_m_one = force->numeric(FLERR,arg[iarg+1]);
      kink_rot_one = force->numeric(FLERR,arg[iarg+2]);
      if (kink_m_one <= 0.0 || kink_rot_one <= 0.0)
        error->all(FLERR,"Bond parallel: kink moment and rotation must be > 0");
      iarg += 3;
      continue;
    }
    if (iarg+2 > narg) error->all(FLERR,"Incorrect args for bond coefficients");
    double value = force->numeric(FLERR,arg[iarg+1]);
    if (strcmp(arg[iarg],"radius") == 0) {
      if (value <= 0.0) error->all(FLERR,"Bond parallel: radius must be > 0");
      rb_one = value;
      factor_one = 0.0;
    } else if (strcmp(arg[iarg],"radius_factor") == 0) {
      if (value <= 0.0) error->all(FLERR,"Bond parallel: radius_factor must be > 0");
      factor_one = value;
      rb_one = 0.0;
    } else if (strcmp(arg[iarg],"damp") == 0) {
      if (value < 0.0) error->all(FLERR,"Bond parallel: damp must be >= 0");
      damp_one = value;
    } else if (strcmp(arg[iarg],"kink_residual") == 0) {
      if (value < 0.0 || value > 1.0)
        error->all(FLERR,"Bond parallel: kink_residual must be in [0,1]");
      residual_one = value;
    } else error->all(FLERR,"Incorrect args for bond coefficients");
    iarg += 2;
  }
  if (rb_one <= 0.0 && factor_one <= 0.0)
    error->all(FLERR,"Bond parallel: give radius R or radius_factor L");
  if (residual_one != 1.0 && kink_m_one <= 0.0)
    error->all(FLERR,"Bond parallel: kink_residual needs kink M THETA");

  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    kn[i] = kn_one;
    kt[i] = kt_one;
    sigma_max[i] = smax_one;
    tau_max[i] = tmax_one;
    rb[i] = rb_one;
    rb_factor[i] = factor_one;
    damp[i] = damp_one;
    kink_moment[i] = kink_m_one;
    kink_rotation[i] = kink_rot_one;
    kink_soften[i] = kink_m_one > 0.0 ? (1.0 - residual_one)/kink_rot_one : 0.0;
    setflag[i] = 1;
    count++;
  }

  if (count == 0) error->all(FLERR,"Incorrect args for bond coefficients");
}

/* ----------------------------------------------------------------------
   checks, and the per-bond history fix (made here, before Modify::init,
   so that a restart file's per-atom history is handed to it)
------------------------------------------------------------------------- */

void BondParallel::init_style()
{
  if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag ||
      !atom->torque_flag)
    error->all(FLERR,"Bond style parallel requires atom attributes "
               "radius, rmass, omega, torque");
  if (!force->newton_bond)
    error->all(FLERR,"Bond style parallel requires newton_bond on");
  if (!comm->ghost_velocity)
    error->all(FLERR,"Bond style parallel requires ghost atoms store velocity");

  int ifix = modify->find_fix(HIST_FIX_ID);
  if (ifix < 0) {
    char *fixarg[3];
    fixarg[0] = (char *) HIST_FIX_ID;
    fixarg[1] = (char *) "all";
    fixarg[2] = (char *) "bond/parallel/history";
    modify->add_fix(3,fixarg);
    ifix = modify->find_fix(HIST_FIX_ID);
  }
  if (strcmp(modify->fix[ifix]->style,"bond/parallel/history") != 0)
    error->all(FLERR,"Fix ID " HIST_FIX_ID " is taken by another fix style");
  fix_hist = static_cast<FixBondParallelHistory *>(modify->fix[ifix]);
  if (fix_hist->slots() < atom->bond_per_atom)
    error->all(FLERR,"Bond style parallel: bonds per atom grew after the "
               "bond history was created");

  derive_type_constants();
  open_events();
}

/* ----------------------------------------------------------------------
   one events file per proc; proc 0 writes FILE itself
------------------------------------------------------------------------- */

void BondParallel::open_events()
{
  if (!events_file || events) return;
  char *name = new char[strlen(events_file)+16];
  if (comm->me == 0) strcpy(name,events_file);
  else sprintf(name,"%s.%d",events_file,comm->me);
  events = fopen(name,"w");
  if (!events) {
    char str[512];
    snprintf(str,512,"Cannot open bond events file %s",name);
    delete [] name;
    error->one(FLERR,str);
  }
  delete [] name;
  fprintf(events,"# step time tag1 tag2 x y z mode sigma_pa tau_pa\n");
  fflush(events);
}

/* ----------------------------------------------------------------------
   bond slot of local atom i that holds its bond of this type to tag jtag
------------------------------------------------------------------------- */

int BondParallel::find_slot(int i, int jtag, int type)
{
  return slot_of(atom->num_bond,atom->bond_atom,atom->bond_type,i,jtag,type);
}

/* ---------------------------------------------------------------------- */

double BondParallel::bond_radius(int type, int i, int j)
{
  if (rb_factor[type] > 0.0) {
    double *radius = atom->radius;
    double rmin = radius[i] < radius[j] ? radius[i] : radius[j];
    return rb_factor[type]*rmin;
  }
  return rb[type];
}

/* ---------------------------------------------------------------------- */

void BondParallel::break_bond(int i, int m, int type, int mode,
                              double sigma, double tau, const double *pos)
{
  atom->bond_type[i][m] = -type;
  if (fix_hist) fix_hist->slot(i,m)[BPH_STATE] = mode;
  if (events) {
    fprintf(events,BIGINT_FORMAT " %.10g %d %d %.10g %.10g %.10g %s %.6g %.6g\n",
            update->ntimestep,update->get_cur_time(),atom->tag[i],
            atom->bond_atom[i][m],pos[0],pos[1],pos[2],mode_name[mode],
            sigma,tau);
    events_pending = 1;   // compute() flushes once per step, not per line
  }
}

/* ----------------------------------------------------------------------
   a partner that is gone (deleted, or lost through a wall) breaks the
   bond instead of aborting the run. Called by neighbor while it builds
   the bond list. On one proc a partner that is not known is gone. On
   several it may also be an atom of another proc beyond the ghost
   cutoff, a bond serial would keep: such bonds are only noted here, and
   compute() decides with all procs (resolve_missing)
------------------------------------------------------------------------- */

int BondParallel::partner_missing(int i, int m)
{
  int type = atom->bond_type[i][m];
  if (type <= 0) return 1;
  if (comm->nprocs == 1) {
    break_bond(i,m,type,BP_PARTNER_MISSING,0.0,0.0,atom->x[i]);
    if (events_pending) {
      fflush(events);
      events_pending = 0;
    }
    return 1;
  }
  if (nmissing == maxmissing) {
    maxmissing += 16;
    memory->grow(missing,3*maxmissing,"bond:missing");
  }
  missing[3*nmissing] = atom->tag[i];
  missing[3*nmissing+1] = atom->bond_atom[i][m];
  missing[3*nmissing+2] = type;
  nmissing++;
  return 1;
}

/* ----------------------------------------------------------------------
   after each bond-list build with several procs (collective: compute()
   runs on all procs every step): a noted partner that some proc owns is
   an error (ghost cutoff too short), the others are gone and break with
   mode partner_missing. One MPI_Allreduce per reneighboring when no
   partner was missing.
------------------------------------------------------------------------- */

void BondParallel::resolve_missing()
{
  missing_ncalls = neighbor->ncalls;
  int total = 0;
  MPI_Allreduce(&nmissing,&total,1,MPI_INT,MPI_SUM,world);
  if (total == 0) return;

  const int nprocs = comm->nprocs;
  int *counts = new int[nprocs];
  int *displs = new int[nprocs];
  int *partners = new int[total];
  int *mine = new int[nmissing > 0 ? nmissing : 1];
  for (int k = 0; k < nmissing; k++) mine[k] = missing[3*k+1];
  MPI_Allgather(&nmissing,1,MPI_INT,counts,1,MPI_INT,world);
  displs[0] = 0;
  for (int p = 1; p < nprocs; p++) displs[p] = displs[p-1] + counts[p-1];
  MPI_Allgatherv(mine,nmissing,MPI_INT,partners,counts,displs,MPI_INT,world);

  const int nlocal = atom->nlocal;
  int found = 0, found_all = 0, example = 0;
  for (int k = 0; k < total; k++) {
    const int j = atom->map(partners[k]);
    if (j >= 0 && j < nlocal) {
      if (!found) example = partners[k];
      found++;
    }
  }
  MPI_Allreduce(&found,&found_all,1,MPI_INT,MPI_SUM,world);
  delete [] counts;
  delete [] displs;
  delete [] partners;
  delete [] mine;
  if (found_all > 0) {
    int example_all = 0;
    MPI_Allreduce(&example,&example_all,1,MPI_INT,MPI_MAX,world);
    char str[256];
    snprintf(str,sizeof(str),"Bond parallel: %d bond partner(s) (e.g. atom %d) "
             "on another proc beyond the ghost cutoff at step " BIGINT_FORMAT
             "; raise it with communicate single cutoff C (C > longest bond)",
             found_all,example_all,update->ntimestep);
    error->all(FLERR,str);
  }

  for (int k = 0; k < nmissing; k++) {
    const int i = atom->map(missing[3*k]);
    if (i < 0 || i >= nlocal) continue;
    const int m = find_slot(i,missing[3*k+1],missing[3*k+2]);
    if (m < 0) continue;
    break_bond(i,m,missing[3*k+2],BP_PARTNER_MISSING,0.0,0.0,atom->x[i]);
  }
  nmissing = 0;
}

/* ---------------------------------------------------------------------- */

void BondParallel::compute(int eflag, int vflag)
{
  if (eflag || vflag) ev_setup(eflag,vflag);
  else evflag = 0;

  // the bond list was rebuilt: were missing partners gone, or elsewhere?
  if (comm->nprocs > 1 && neighbor->ncalls != missing_ncalls) resolve_missing();

  if (update->setupflag || neighbor->ncalls != slots_ncalls) find_slots();
  compute_list(eflag);

  if (events_pending) {
    fflush(events);
    events_pending = 0;
  }
}

/* ----------------------------------------------------------------------
   each bond-list entry's slot, once per bond-list build. Local indices and
   bond slots change only when neighbor rebuilds the list (atoms migrate
   or are sorted then) or between runs (every setup searches again); a
   bond that breaks meanwhile keeps its slot with a negative type, which
   compute_list checks. Of two bonds of the same pair and type this finds
   the first; compute_list searches again once that one broke.
------------------------------------------------------------------------- */

void BondParallel::find_slots()
{
  const int nbondlist = neighbor->nbondlist;
  if (nbondlist > maxslots) {
    maxslots = nbondlist + nbondlist/4 + 16;
    memory->destroy(slots);
    memory->destroy(blockable);
    memory->create(slots,maxslots,"bond:slots");
    memory->create(blockable,maxslots,"bond:blockable");
  }
  int **bondlist = neighbor->bondlist;
  const int *tag = atom->tag;
  for (int n = 0; n < nbondlist; n++) {
    const int type = bondlist[n][2];
    slots[n] = type > 0 ? slot_of(atom->num_bond,atom->bond_atom,atom->bond_type,
                                  bondlist[n][0],tag[bondlist[n][1]],type) : -1;
  }
  slots_ncalls = neighbor->ncalls;

  // a slot that two entries share (two bonds of the same pair and type) is
  // left to the scalar loop, which finds the second its own slot once the
  // first broke; marked by a count per owner slot
  const int nlocal = atom->nlocal, per = atom->bond_per_atom;
  const int nuses = nlocal*per > 0 ? nlocal*per : 1;
  if (nuses > maxuses) {
    maxuses = nuses + nuses/4;
    memory->destroy(uses);
    memory->create(uses,maxuses,"bond:uses");
  }
  memset(uses,0,sizeof(int)*nuses);
  for (int n = 0; n < nbondlist; n++)
    if (slots[n] >= 0) uses[bondlist[n][0]*per + slots[n]]++;

  // four entries from n on make a block if all are intact, have slots of
  // their own, and are of one type with a fixed bond radius
  int run = 0;       // entries ending at n that could join a block
  for (int n = nbondlist - 1; n >= 0; n--) {
    const int type = bondlist[n][2];
    const int ok = slots[n] >= 0 && uses[bondlist[n][0]*per + slots[n]] == 1 &&
      rb_factor[type] <= 0.0;
    run = ok && (run == 0 || bondlist[n+1][2] == type) ? run + 1 : (ok ? 1 : 0);
    blockable[n] = run >= 4 ? BLOCK_GATHER : BLOCK_NONE;
  }

  // a block whose bonds join atoms a, a+1, ..., a+4 in turn (a straw read
  // in order, while the atoms keep that order) loads and adds its atoms'
  // rows as whole vectors
  for (int n = 0; n + 4 <= nbondlist; n++) {
    if (!blockable[n]) continue;
    const int a = bondlist[n][0];
    int chain = 1;
    for (int k = 0; k < 4; k++)
      chain &= bondlist[n+k][0] == a + k && bondlist[n+k][1] == a + k + 1;
    if (chain) blockable[n] = BLOCK_CHAIN;
  }
}

/* ----------------------------------------------------------------------
   the bond of list entry n broke in this pass: its slot is gone, and no
   block that holds it may start
------------------------------------------------------------------------- */

inline void BondParallel::entry_broke(int n)
{
  slots[n] = -1;
  for (int k = n - 3 > 0 ? n - 3 : 0; k <= n; k++) blockable[k] = 0;
}

/* ----------------------------------------------------------------------
   four bonds at once (GCC vector extensions: one AVX2 register per
   quantity in compute_list_v3, the only copy of the loop with blocks on
   x86-64; generic vectors elsewhere).
   Why: a bond's ~250 operations are one long dependency chain; four
   independent chains side by side take about the time of one. The
   arithmetic is the scalar loop's, operation for operation and in its
   order (the same written-out FMAs, no implicit contraction in this
   file), so each lane's result is the one
   the scalar loop gives, bit for bit; `kernel scalar` is the reference.
   Only the common path is vectorised: if a bond of the four needs
   anything else (a stored vector's axis turned by more than ~1e-3 rad, a
   spin angle beyond the series, a bond past its kink cap, one that breaks
   or nears a strength), the block does nothing and returns 0, and the
   scalar loop takes the first bond. A block starts only where all four
   bonds are intact, distinct, of one fixed-radius type and share the
   cached damping. History rows are read and written whole; a chain's
   atoms (a..a+4) as rows too, other blocks' atoms one by one, and forces
   are added in the bond list's order, as the scalar loop adds them (two
   bonds of a chain share an atom). Returns 4 or 0.
------------------------------------------------------------------------- */

static inline __attribute__((always_inline)) v4d vabs(v4d a)
{
  return (v4d) ((v4l) a & (v4l) {0x7fffffffffffffffL,0x7fffffffffffffffL,
                                 0x7fffffffffffffffL,0x7fffffffffffffffL});
}

// mad, nmad and msub on four lanes: one vfmadd where the blocks run on
// x86-64 (compute_list_v3 inlines it), a lane-by-lane fma elsewhere. Not
// always_inline: the blocks are first compiled for the baseline, where
// the intrinsic may not be inlined, and the v3 copy's flatten inlines it
#if BP_DISPATCH
static inline __attribute__((target("arch=x86-64-v3"))) v4d vmad(v4d a, v4d b, v4d c)
{
  return (v4d) _mm256_fmadd_pd((__m256d) a,(__m256d) b,(__m256d) c);
}
#else
static inline __attribute__((always_inline)) v4d vmad(v4d a, v4d b, v4d c)
{
  v4d r;
  for (int l = 0; l < 4; l++) r[l] = __builtin_fma(a[l],b[l],c[l]);
  return r;
}
#endif

static inline __attribute__((always_inline)) v4d vnmad(v4d a, v4d b, v4d c)
{
  return vmad(-a,b,c);
}

static inline __attribute__((always_inline)) v4d vmsub(v4d a, v4d b, v4d p)
{
  return vmad(a,b,-p);
}

static inline __attribute__((always_inline)) v4d vdot(const v4d *a,
                                                        const v4d *b)
{
  return vmad(a[2],b[2],vmad(a[1],b[1],a[0]*b[0]));
}

static inline __attribute__((always_inline)) void vcross(const v4d *a, const v4d *b,
                                                          v4d *c)
{
  c[0] = vmsub(a[1],b[2],a[2]*b[1]);
  c[1] = vmsub(a[2],b[0],a[0]*b[2]);
  c[2] = vmsub(a[0],b[1],a[1]*b[0]);
}

// rotate_perpendicular on four lanes: series scale only; lanes where the
// scalar code would take its exact branch are flagged in `odd`
static inline __attribute__((always_inline))
void vrotate(v4d *v, const v4d *n, v4d inv2, v4d c, v4d s, v4l &odd)
{
  const v4d vn = vdot(v,n);
  const v4d p[3] = {vnmad(vn,n[0],v[0]), vnmad(vn,n[1],v[1]), vnmad(vn,n[2],v[2])};
  const v4d pr = vn*vn*inv2;
  odd |= ~(pr < 1e-6);
  const v4d scale = vmad(pr,vmad(splat(0.375),pr,splat(0.5)),splat(1.0));
  const v4d cs = c*scale, ss = s*scale;
  v4d nxp[3];
  vcross(n,p,nxp);
  for (int k = 0; k < 3; k++) v[k] = vmad(p[k],cs,nxp[k]*ss);
}

// unaligned loads and stores of four doubles
static inline __attribute__((always_inline)) v4d load4(const double *p)
{
  v4d r;
  __builtin_memcpy(&r,p,sizeof(r));
  return r;
}

static inline __attribute__((always_inline)) void store4(double *p, v4d r)
{
  __builtin_memcpy(p,&r,sizeof(r));
}

// rows a, b, c, d -> columns: the four bonds' history rows, four values at
// a time, as lanes (and back: the transpose is its own inverse)
static inline __attribute__((always_inline))
void transpose4(v4d &a, v4d &b, v4d &c, v4d &d)
{
  const v4d t0 = __builtin_shuffle(a,b,(v4l) {0,4,2,6});
  const v4d t1 = __builtin_shuffle(a,b,(v4l) {1,5,3,7});
  const v4d t2 = __builtin_shuffle(c,d,(v4l) {0,4,2,6});
  const v4d t3 = __builtin_shuffle(c,d,(v4l) {1,5,3,7});
  a = __builtin_shuffle(t0,t2,(v4l) {0,1,4,5});
  b = __builtin_shuffle(t1,t3,(v4l) {0,1,4,5});
  c = __builtin_shuffle(t0,t2,(v4l) {2,3,6,7});
  d = __builtin_shuffle(t1,t3,(v4l) {2,3,6,7});
}

// the 3-vectors of four consecutive atoms (12 doubles at p: x0 y0 z0 x1 |
// y1 z1 x2 y2 | z2 x3 y3 z3) as x, y and z lanes, and back
static inline __attribute__((always_inline)) void load_rows3(const double *p, v4d *out)
{
  const v4d A = load4(p), B = load4(p+4), C = load4(p+8);
  out[0] = __builtin_shuffle(__builtin_shuffle(A,B,(v4l) {0,3,6,7}),C,(v4l) {0,1,2,5});
  out[1] = __builtin_shuffle(__builtin_shuffle(A,B,(v4l) {1,4,7,7}),C,(v4l) {0,1,2,6});
  out[2] = __builtin_shuffle(__builtin_shuffle(A,B,(v4l) {2,5,5,5}),C,(v4l) {0,1,4,7});
}

static inline __attribute__((always_inline)) void store_rows3(double *p, const v4d *in)
{
  const v4d X = in[0], Y = in[1], Z = in[2];
  store4(p,__builtin_shuffle(__builtin_shuffle(X,Y,(v4l) {0,4,0,1}),Z,(v4l) {0,1,4,3}));
  store4(p+4,__builtin_shuffle(__builtin_shuffle(Y,Z,(v4l) {1,5,2,2}),X,(v4l) {0,1,6,2}));
  store4(p+8,__builtin_shuffle(__builtin_shuffle(Z,X,(v4l) {2,7,3,3}),Y,(v4l) {0,1,7,2}));
}

// lane 3 of three vectors: (x[3], y[3], z[3], z[3])
static inline __attribute__((always_inline)) v4d lane3(const v4d *in)
{
  return __builtin_shuffle(__builtin_shuffle(in[0],in[1],(v4l) {3,7,3,7}),in[2],
                           (v4l) {0,1,7,7});
}

// one atom's row (3 doubles at p) += or -= the first three lanes of t; the
// fourth double at p, another atom's or past the array, is not touched
#if BP_DISPATCH
static inline __attribute__((target("arch=x86-64-v3"))) void add_row3(double *p, v4d t)
{
  const __m256i m = _mm256_setr_epi64x(-1,-1,-1,0);
  _mm256_maskstore_pd(p,m,_mm256_add_pd(_mm256_maskload_pd(p,m),(__m256d) t));
}

static inline __attribute__((target("arch=x86-64-v3"))) void sub_row3(double *p, v4d t)
{
  const __m256i m = _mm256_setr_epi64x(-1,-1,-1,0);
  _mm256_maskstore_pd(p,m,_mm256_sub_pd(_mm256_maskload_pd(p,m),(__m256d) t));
}
#else
static inline __attribute__((always_inline)) void add_row3(double *p, v4d t)
{
  for (int k = 0; k < 3; k++) p[k] += t[k];
}

static inline __attribute__((always_inline)) void sub_row3(double *p, v4d t)
{
  for (int k = 0; k < 3; k++) p[k] -= t[k];
}
#endif

// the 3-vector rows (per-atom array base) of the block's atoms i1 and i2 as
// lanes: a chain's atoms i1[0]..i1[0]+4 as whole rows, else one by one
static inline __attribute__((always_inline))
void load_pairs(const double *base, const int chain, const int *i1, const int *i2,
                v4d *li, v4d *lj)
{
  if (chain) {
    const double *p = base + 3*i1[0];
    load_rows3(p,li);
    for (int c = 0; c < 3; c++) {
      const double last = p[12+c];
      lj[c] = __builtin_shuffle(li[c],(v4d) {last,last,last,last},(v4l) {1,2,3,4});
    }
    return;
  }
  for (int c = 0; c < 3; c++) {
    li[c] = (v4d) {base[3*i1[0]+c], base[3*i1[1]+c], base[3*i1[2]+c], base[3*i1[3]+c]};
    lj[c] = (v4d) {base[3*i2[0]+c], base[3*i2[1]+c], base[3*i2[2]+c], base[3*i2[3]+c]};
  }
}

inline __attribute__((always_inline))
int BondParallel::block4(const PassArrays &pa, int n0, double dt)
{
  // one copy of the block per kind of load: where both kinds met in one
  // body, their vectors were merged through the stack
  if (blockable[n0] == BLOCK_CHAIN) return block4_of(pa,n0,dt,1);
  if (blockable[n0] == BLOCK_GATHER) return block4_of(pa,n0,dt,0);
  return 0;
}

inline __attribute__((always_inline))
int BondParallel::block4_of(const PassArrays &pa, int n0, double dt, const int chain)
{
  int **bondlist = pa.bondlist;
  const double *radius = pa.radius;
  const double *rmass = pa.rmass;
  const int *row0 = bondlist[n0];
  const int type = row0[2];
  const int damped = damp[type] > 0.0;
  const BlockConst &bc = bconst[type];
  // a chain's atoms are a, a+1, ..., a+4: nothing more to read of the list
  const int a = row0[0];
  int i1[4], i2[4];
  for (int k = 0; k < 4; k++) {
    i1[k] = chain ? a + k : bondlist[n0+k][0];
    i2[k] = chain ? a + k + 1 : bondlist[n0+k][1];
  }
#define SCALARS(a) ((v4d) {a[i1[0]], a[i1[1]], a[i1[2]], a[i1[3]]})
#define SCALARSJ(a) ((v4d) {a[i2[0]], a[i2[1]], a[i2[2]], a[i2[3]]})
  const v4d ri = chain ? load4(radius + a) : SCALARS(radius);
  const v4d rj = chain ? load4(radius + a + 1) : SCALARSJ(radius);
  if (damped) {
    const v4d mi = chain ? load4(rmass + a) : SCALARS(rmass);
    const v4d mj = chain ? load4(rmass + a + 1) : SCALARSJ(rmass);
    const v4l other = (mi != bc.mi) | (mj != bc.mj) | (ri != bc.ri) | (rj != bc.rj);
    if (other[0] | other[1] | other[2] | other[3]) return 0;
  }
  double *h[4];
  for (int k = 0; k < 4; k++) h[k] = pa.hist[i1[k]] + slots[n0+k]*BPH_NHIST;

  const double *x = pa.x, *v = pa.v, *omega = pa.omega;

  // each quantity is loaded where it is first needed, so that fewer of
  // them are live at once (AVX2 has 16 vector registers)

  // geometry: unit axis from i1 to i2, contact point midway in the gap
  v4d nrm[3], r, ci, cj;
  {
    v4d xi[3], xj[3];
    load_pairs(x,chain,i1,i2,xi,xj);
    const v4d del[3] = {xj[0]-xi[0], xj[1]-xi[1], xj[2]-xi[2]};
    const v4d rsq = vdot(del,del);
    // a sqrt per lane is one vsqrtpd with -fno-math-errno
    for (int l = 0; l < 4; l++) r[l] = sqrt(rsq[l]);
    const v4d rinv = 1.0/r;
    for (int c = 0; c < 3; c++) nrm[c] = del[c]*rinv;
    ci = vmad(splat(0.5),r - ri - rj,ri);
    cj = r - ci;
  }
  v4l odd = r == 0.0;       // the scalar loop skips a bond of length 0

  // relative motion at the contact point, and the pair's mean spin about n
  v4d vn, wn, vt[3], wt[3], spin_dt;
  {
    v4d wi[3], wj[3];
    load_pairs(omega,chain,i1,i2,wi,wj);
    const v4d sw[3] = {vmad(ci,wi[0],cj*wj[0]), vmad(ci,wi[1],cj*wj[1]),
                       vmad(ci,wi[2],cj*wj[2])};
    const v4d wrel[3] = {wj[0] - wi[0], wj[1] - wi[1], wj[2] - wi[2]};
    wn = vdot(wrel,nrm);
    for (int c = 0; c < 3; c++) wt[c] = vnmad(wn,nrm[c],wrel[c]);
    spin_dt = 0.5*(vdot(wi,nrm) + vdot(wj,nrm))*dt;
    v4d vi[3], vj[3];
    load_pairs(v,chain,i1,i2,vi,vj);
    const v4d dv[3] = {vj[0] - vi[0], vj[1] - vi[1], vj[2] - vi[2]};
    vn = vdot(dv,nrm);
    v4d swxn[3];
    vcross(sw,nrm,swxn);
    for (int c = 0; c < 3; c++) vt[c] = vnmad(vn,nrm[c],dv[c]) - swxn[c];
  }
#undef SCALARS
#undef SCALARSJ

  // the history rows' first 8 values (BPH_*: r0 Ft | Mb twist) as lanes;
  // state and kink are not needed on this path
  v4d H[8];
  for (int q = 0; q < 2; q++) {
    for (int k = 0; k < 4; k++) H[4*q+k] = load4(h[k] + 4*q);
    transpose4(H[4*q],H[4*q+1],H[4*q+2],H[4*q+3]);
  }
  v4d Ft[3] = {H[BPH_FT], H[BPH_FT+1], H[BPH_FT+2]};
  v4d Mb[3] = {H[BPH_MB], H[BPH_MB+1], H[BPH_MB+2]};
  v4d twist_mag = H[BPH_TWIST];
  v4d r0 = H[BPH_R0];
  r0 = r0 <= 0.0 ? r : r0;

  // carry the stored loads along with the bond's rotation
  const v4d ft2 = vdot(Ft,Ft), mb2 = vdot(Mb,Mb);
  const v4d zero = {0.0,0.0,0.0,0.0};
  const v4d ft_inv2 = ft2 > 0.0 ? 1.0/ft2 : zero;
  const v4d mb_inv2 = mb2 > 0.0 ? 1.0/mb2 : zero;
  // small_sincos' series (exactly 1, 0 for no spin)
  odd |= ~(vabs(spin_dt) < 1e-3);
  const v4d a2 = spin_dt*spin_dt;
  const v4d cs = vnmad(a2,vnmad(a2,splat(1.0/24.0),splat(0.5)),splat(1.0));
  const v4d sn = spin_dt*vnmad(a2,vnmad(a2,splat(1.0/120.0),splat(1.0/6.0)),splat(1.0));
  vrotate(Ft,nrm,ft_inv2,cs,sn,odd);
  vrotate(Mb,nrm,mb_inv2,cs,sn,odd);

  twist_mag = vmad(bc.ktJ*dt,wn,twist_mag);
  const v4d ktA_dt = bc.ktA*dt, knJ2_dt = bc.knJ2*dt;
  for (int k = 0; k < 3; k++) {
    Ft[k] = vmad(ktA_dt,vt[k],Ft[k]);
    Mb[k] = vmad(knJ2_dt,wt[k],Mb[k]);
  }
  const v4d Fn = bc.knA*(r - r0);
  const v4d Mb2 = vdot(Mb,Mb);
  const double mk = kink_moment[type];
  if (kink_soften[type] > 0.0) {
    // a softening hinge carries less than mk once it has turned: its cap
    // as the scalar loop computes it, lane by lane
    v4d cap;
    for (int l = 0; l < 4; l++) cap[l] = kink_cap(type,h[l][BPH_KINK]);
    odd |= Mb2 > cap*cap;
  } else if (mk > 0.0) odd |= Mb2 > mk*mk;

  const v4d Ft2 = vdot(Ft,Ft);
  const v4d s_left = vnmad(Fn,bc.invA,bc.smax);
  const v4d t_left = vnmad(bc.kRJ,vabs(twist_mag),bc.tmax);
  const double tol = 1e-9;
  const v4l intact =
    (s_left > tol*(bc.smax + vabs(Fn*bc.invA))) &
    (bc.kRJ2*Mb2 < (1.0 - tol)*s_left*s_left) &
    (t_left > tol*(bc.tmax + bc.kRJ*vabs(twist_mag))) &
    (Ft2*bc.invA2 < (1.0 - tol)*t_left*t_left);

  v4d fdn = {0.0,0.0,0.0,0.0};
  v4d fdt[3] = {fdn,fdn,fdn}, mdw[3] = {fdn,fdn,fdn};
  if (damped) {
    fdn = bc.cn*vn;
    for (int k = 0; k < 3; k++) {
      fdt[k] = bc.ct*vt[k];
      mdw[k] = vmad(bc.ctw*wn,nrm[k],bc.cb*wt[k]);
    }
  }
  v4d F1[3], M1[3];
  for (int k = 0; k < 3; k++) {
    F1[k] = vmad(Fn + fdn,nrm[k],Ft[k]) + fdt[k];
    M1[k] = vmad(twist_mag,nrm[k],Mb[k]) + mdw[k];
  }
  v4d nxF[3];
  vcross(nrm,F1,nxF);
  v4d Ti[3], Tj[3];
  for (int k = 0; k < 3; k++) {
    Ti[k] = vmad(ci,nxF[k],M1[k]);
    Tj[k] = vmsub(cj,nxF[k],M1[k]);
  }

  double *f = pa.f, *torque = pa.torque;
  const v4l fine = ~odd & intact;
  if (fine[0] & fine[1] & fine[2] & fine[3]) {
    // the common case: all four hold and none needs the scalar loop. The
    // history rows go back whole (state and kink as they were read); a
    // chain's forces are added as the scalar loop adds them, atom a+k
    // getting (f - F1 of bond k-1) + F1 of bond k (x - (+0) and
    // x + (-0) are exact, for atom a)
    H[BPH_R0] = r0;
    H[BPH_TWIST] = twist_mag;
    for (int k = 0; k < 3; k++) {
      H[BPH_FT+k] = Ft[k];
      H[BPH_MB+k] = Mb[k];
    }
    for (int q = 0; q < 2; q++) {
      transpose4(H[4*q],H[4*q+1],H[4*q+2],H[4*q+3]);
      for (int k = 0; k < 4; k++) store4(h[k] + 4*q,H[4*q+k]);
    }
    if (chain) {
      const v4d pz = {0.0,0.0,0.0,0.0}, nz = {-0.0,-0.0,-0.0,-0.0};
      const v4l before = {0,4,5,6};
      double *pf = f + 3*a, *pt = torque + 3*a;
      v4d fa[3], ta[3];
      load_rows3(pf,fa);
      load_rows3(pt,ta);
      for (int k = 0; k < 3; k++) {
        fa[k] = (fa[k] - __builtin_shuffle(pz,F1[k],before)) + F1[k];
        ta[k] = (ta[k] + __builtin_shuffle(nz,Tj[k],before)) + Ti[k];
      }
      store_rows3(pf,fa);
      store_rows3(pt,ta);
      // atom a+4: the last bond's lane 3
      sub_row3(pf + 12,lane3(F1));
      add_row3(pt + 12,lane3(Tj));
      return 4;
    }
    for (int l = 0; l < 4; l++) {
      double *fi = f + 3*i1[l], *fj = f + 3*i2[l];
      double *ti = torque + 3*i1[l], *tj = torque + 3*i2[l];
      for (int k = 0; k < 3; k++) {
        fi[k] += F1[k][l];
        ti[k] += Ti[k][l];
        fj[k] -= F1[k][l];
        tj[k] += Tj[k][l];
      }
    }
    return 4;
  }

  // else none: the scalar loop takes this bond, and a block may start at
  // the next (the same operations, so the same bits). Why not lane by
  // lane: a lane picked by a variable index keeps every vector in memory
  return 0;
}

/* ----------------------------------------------------------------------
   the bonds of the list. On x86-64 built by GCC the loop exists twice:
   with the four-bond blocks for a CPU of x86-64-v3 (AVX2 and FMA; chosen
   once, at the bond style's creation), and without them (one bond at a
   time, libm's fma) for any other. The v3 copy is flattened, so that
   the blocks' FMA intrinsics are inlined into a function that may use
   them. An x86-64-v4 (AVX-512) copy was dropped: its 32 registers spill
   less, yet on an Intel Xeon it took 35 ns per bond-step against AVX2's
   27 (bench.bonds; docs/liggghts-build.md, "Compiler flags"). The build
   turns implicit contraction off for this file: every fused
   multiply-add is written out, so both copies do the same IEEE
   operations in the same order (a chaotic heap would otherwise take
   another path on another CPU).
------------------------------------------------------------------------- */

void BondParallel::compute_list(int eflag)
{
#if BP_DISPATCH
  if (cpu_v3 && kernel != KERNEL_BASELINE) compute_list_v3(eflag);
  else compute_bonds<0>(eflag);
#else
  compute_bonds<1>(eflag);
#endif
}

#if BP_DISPATCH
__attribute__((flatten, target("arch=x86-64-v3")))
void BondParallel::compute_list_v3(int eflag)
{
  compute_bonds<1>(eflag);
}
#endif

template <int BLOCKS>
inline void BondParallel::compute_bonds(int eflag)
{
  double **x = atom->x;
  double **v = atom->v;
  double **omega = atom->omega;
  double **f = atom->f;
  double **torque = atom->torque;
  const double *radius = atom->radius;
  const double *rmass = atom->rmass;
  const int *tag = atom->tag;
  const int *num_bond = atom->num_bond;
  int **bond_atom = atom->bond_atom;
  int **bond_type = atom->bond_type;
  int **bondlist = neighbor->bondlist;
  const int nbondlist = neighbor->nbondlist;
  const int nlocal = atom->nlocal;
  // setup() computes forces again at the start of every run although no
  // time has passed: increments then would load the bond a second time
  const double dt = update->setupflag ? 0.0 : update->dt;

  // four bonds at a time where they allow it, else one

  if (nbondlist == 0) return;      // (and the arrays below may not exist)
  const int blocks = BLOCKS && kernel == KERNEL_BLOCKS && !evflag;
  // per-atom arrays are one block of 3 doubles per atom (Memory::grow), so
  // atom i's row is base + 3 i: no row pointer to load per atom
  const PassArrays pa = {bondlist, x[0], v[0], omega[0], radius, rmass, f[0], torque[0],
                         fix_hist->rows()};
  for (int n = 0; n < nbondlist; n++) {
    if constexpr (BLOCKS) {
      if (blocks && n + 4 <= nbondlist) {
        const int done = block4(pa,n,dt);
        if (done == 4) {
          n += 3;
          continue;
        }
        n += done;      // the bond the block could not take
      }
    }
    const int i1 = bondlist[n][0];     // owner of the bond, always local
    const int i2 = bondlist[n][1];
    const int type = bondlist[n][2];
    if (type <= 0) continue;
    // the owner's slot of this bond (type > 0: not broken since reneighbor);
    // a second bond of the same pair and type has its own, once its twin
    // broke earlier in this pass
    int m = slots[n];
    if (m < 0) continue;
    if (bond_type[i1][m] != type) {
      m = slot_of(num_bond,bond_atom,bond_type,i1,tag[i2],type);
      if (m < 0) continue;
    }
    double *h = fix_hist->slot(i1,m);

    // everything of both atoms in locals: the stores into h and f below
    // would otherwise make the compiler reload them

    const double *xi = x[i1], *xj = x[i2];
    const double *oi = omega[i1], *oj = omega[i2];
    const double *vi = v[i1], *vj = v[i2];
    const double ri = radius[i1], rj = radius[i2];
    const double wi[3] = {oi[0], oi[1], oi[2]}, wj[3] = {oj[0], oj[1], oj[2]};

    // geometry: unit axis from i1 to i2, contact point midway in the gap

    const double del[3] = {xj[0]-xi[0], xj[1]-xi[1], xj[2]-xi[2]};
    const double r = sqrt(dot3(del,del));
    if (r == 0.0) continue;
    const double rinv = 1.0/r;
    const double ft2 = dot3(&h[BPH_FT],&h[BPH_FT]);
    const double mb2 = dot3(&h[BPH_MB],&h[BPH_MB]);
    const double ft_inv2 = ft2 > 0.0 ? 1.0/ft2 : 0.0;
    const double mb_inv2 = mb2 > 0.0 ? 1.0/mb2 : 0.0;
    const double nrm[3] = {del[0]*rinv, del[1]*rinv, del[2]*rinv};
    if (h[BPH_R0] <= 0.0) h[BPH_R0] = r;

    const double ci = mad(0.5,r - ri - rj,ri);
    const double cj = r - ci;
    TypeConst tcv;
    const TypeConst *tc = &tconst[type];
    if (rb_factor[type] > 0.0) {
      type_constants(type,rb_factor[type]*(ri < rj ? ri : rj),tcv);
      tc = &tcv;
    }

    // relative motion of i2 with respect to i1 at the contact point

    // v_j + w_j x (-cj n) - v_i - w_i x (ci n) = dv - (ci w_i + cj w_j) x n;
    // the cross product is perpendicular to n, so vn = dv.n
    const double dv[3] = {vj[0] - vi[0], vj[1] - vi[1], vj[2] - vi[2]};
    const double sw[3] = {mad(ci,wi[0],cj*wj[0]), mad(ci,wi[1],cj*wj[1]),
                          mad(ci,wi[2],cj*wj[2])};
    const double vn = dot3(dv,nrm);
    const double wrel[3] = {wj[0] - wi[0], wj[1] - wi[1], wj[2] - wi[2]};
    const double wn = dot3(wrel,nrm);
    double swxn[3];
    cross3(sw,nrm,swxn);
    const double vt[3] = {nmad(vn,nrm[0],dv[0]) - swxn[0], nmad(vn,nrm[1],dv[1]) - swxn[1],
                          nmad(vn,nrm[2],dv[2]) - swxn[2]};
    const double wt[3] = {nmad(wn,nrm[0],wrel[0]), nmad(wn,nrm[1],wrel[1]),
                          nmad(wn,nrm[2],wrel[2])};

    // carry the stored loads along with the bond's rotation, then add
    // this step's increments

    double *Ft = &h[BPH_FT];
    double *Mb = &h[BPH_MB];
    const double spin_dt = 0.5*(dot3(wi,nrm) + dot3(wj,nrm))*dt;
    double cs, sn;
    small_sincos(spin_dt,&cs,&sn);
    rotate_perpendicular(Ft,nrm,ft_inv2,cs,sn);
    rotate_perpendicular(Mb,nrm,mb_inv2,cs,sn);

    // the twisting moment is about the axis, whichever way it turned: a
    // signed magnitude. (Each stiffness times dt first: the blocks form
    // it once for four bonds)
    const double twist_mag = mad(tc->ktJ*dt,wn,h[BPH_TWIST]);
    h[BPH_TWIST] = twist_mag;
    const double ktA_dt = tc->ktA*dt, knJ2_dt = tc->knJ2*dt;
    for (int k = 0; k < 3; k++) {
      Ft[k] = mad(ktA_dt,vt[k],Ft[k]);
      Mb[k] = mad(knJ2_dt,wt[k],Mb[k]);
    }
    const double Fn = tc->knA*(r - h[BPH_R0]);

    // a kinked tube carries no more than its cap (the kink moment, less
    // as a softening hinge turns): the part of this step's bending beyond
    // it is hinge rotation, and the hinge tears after kink_rotation of it
    // (compared as squares first: no square root for a bond below the cap)

    if (kink_moment[type] > 0.0) {
      const double cap = kink_cap(type,h[BPH_KINK]);
      const double mb2 = dot3(Mb,Mb);
      if (mb2 > cap*cap) {
        const double mag = sqrt(mb2);
        const double stiff = tc->knJ2 - kink_moment[type]*kink_soften[type];
        if (stiff > 0.0) h[BPH_KINK] += (mag - cap)/stiff;
        else h[BPH_KINK] = kink_rotation[type];  // snap-back
        const double held = kink_cap(type,h[BPH_KINK]);
        const double back = held/mag;
        for (int k = 0; k < 3; k++) Mb[k] *= back;
        if (h[BPH_KINK] >= kink_rotation[type]) {
          double sigma,tau;
          bond_stresses(tc->A,tc->J,tc->R,Fn,held,sqrt(dot3(Ft,Ft)),twist_mag,sigma,
                        tau);
          double pos[3] = {xi[0]+ci*nrm[0], xi[1]+ci*nrm[1], xi[2]+ci*nrm[2]};
          break_bond(i1,m,type,BP_KINK,sigma,tau,pos);
          entry_broke(n);
          continue;
        }
      }
    }

    // strength check on the elastic loads. Far from both strengths (any
    // bond most of the time) squared loads decide, without square roots
    // or divisions; within 1e-9 of a strength the exact stresses do, so
    // a bond breaks at the same step as with the stresses alone

    const double Ft2 = dot3(Ft,Ft);
    const double Mb2 = dot3(Mb,Mb);
    const double smax = sigma_max[type], tmax = tau_max[type];
    const double s_left = nmad(Fn,tc->invA,smax);            // room for bending
    const double t_left = nmad(tc->kRJ,fabs(twist_mag),tmax);  // room for shear
    const double tol = 1e-9;
    const int intact =
      s_left > tol*(smax + fabs(Fn*tc->invA)) &&
      tc->kRJ*tc->kRJ*Mb2 < (1.0 - tol)*s_left*s_left &&
      t_left > tol*(tmax + tc->kRJ*fabs(twist_mag)) &&
      Ft2*(tc->invA*tc->invA) < (1.0 - tol)*t_left*t_left;
    if (!intact) {
      double sigma,tau;
      bond_stresses(tc->A,tc->J,tc->R,Fn,sqrt(Mb2),sqrt(Ft2),twist_mag,sigma,tau);
      if (sigma > smax || tau > tmax) {
        int mode = (sigma/smax >= tau/tmax) ? BP_NORMAL : BP_SHEAR;
        double pos[3] = {xi[0]+ci*nrm[0], xi[1]+ci*nrm[1], xi[2]+ci*nrm[2]};
        break_bond(i1,m,type,mode,sigma,tau,pos);
        entry_broke(n);
        continue;
      }
    }

    // viscous damping as a fraction of each spring's critical damping,
    // with the pair's reduced mass and moment of inertia (the same for
    // every bond of a chain of equal spheres: cached per type)

    double fdn = 0.0, fdt[3] = {0.0,0.0,0.0}, mdw[3] = {0.0,0.0,0.0};
    if (damp[type] > 0.0) {
      const double mi = rmass[i1], mj = rmass[i2];
      DampCache &dc = dcache[type];
      if (mi != dc.mi || mj != dc.mj || ri != dc.ri || rj != dc.rj) {
        double meff = mi*mj/(mi+mj);
        double Ii = 0.4*mi*ri*ri;
        double Ij = 0.4*mj*rj*rj;
        double Ieff = Ii*Ij/(Ii+Ij);
        double b = 2.0*damp[type];
        dc.cn = b*sqrt(meff*kn[type]*tc->A);
        dc.ct = b*sqrt(meff*kt[type]*tc->A);
        dc.ctw = b*sqrt(Ieff*kt[type]*tc->J);
        dc.cb = b*sqrt(Ieff*0.5*kn[type]*tc->J);
        dc.mi = mi; dc.mj = mj; dc.ri = ri; dc.rj = rj;
        refresh_block_const(type);
      }
      fdn = dc.cn*vn;
      for (int k = 0; k < 3; k++) {
        fdt[k] = dc.ct*vt[k];
        mdw[k] = mad(dc.ctw*wn,nrm[k],dc.cb*wt[k]);
      }
    }

    // force and moment on i1; i2 gets the opposite force and moment,
    // each sphere the torque of the force about its centre

    double F1[3],M1[3];
    for (int k = 0; k < 3; k++) {
      F1[k] = mad(Fn + fdn,nrm[k],Ft[k]) + fdt[k];
      M1[k] = mad(twist_mag,nrm[k],Mb[k]) + mdw[k];
    }
    // torques of F1 at ci n about i1 and of -F1 at -cj n about i2
    double nxF[3];
    cross3(nrm,F1,nxF);

    double *fi = f[i1], *fj = f[i2];
    double *ti = torque[i1], *tj = torque[i2];
    for (int k = 0; k < 3; k++) {
      fi[k] += F1[k];
      ti[k] += mad(ci,nxF[k],M1[k]);
      fj[k] -= F1[k];
      tj[k] += msub(cj,nxF[k],M1[k]);
    }

    if (evflag) {
      double ebond = 0.0;
      if (eflag) {
        ebond = 0.5*Fn*Fn/tc->knA + 0.5*Ft2/tc->ktA +
          0.5*twist_mag*twist_mag/tc->ktJ +
          0.5*Mb2/tc->knJ2;
      }
      double d12[3] = {-del[0],-del[1],-del[2]};
      tally(i1,i2,nlocal,ebond,d12,F1);
    }
  }
}

/* ----------------------------------------------------------------------
   energy and virial of one bond; newton_bond is on, so both go in full
   (del = x1 - x2, f1 = force on atom 1, which need not be central)
------------------------------------------------------------------------- */

void BondParallel::tally(int i, int j, int nlocal, double ebond,
                         const double *d, const double *f1)
{
  double ev[6] = {d[0]*f1[0], d[1]*f1[1], d[2]*f1[2],
                  d[0]*f1[1], d[0]*f1[2], d[1]*f1[2]};
  if (eflag_either) {
    if (eflag_global) energy += ebond;
    if (eflag_atom) {
      eatom[i] += 0.5*ebond;
      eatom[j] += 0.5*ebond;
    }
  }
  if (vflag_either) {
    if (vflag_global)
      for (int k = 0; k < 6; k++) virial[k] += ev[k];
    if (vflag_atom)
      for (int k = 0; k < 6; k++) {
        vatom[i][k] += 0.5*ev[k];
        vatom[j][k] += 0.5*ev[k];
      }
  }
  (void) nlocal;
}

/* ----------------------------------------------------------------------
   the reference length is per bond, not per type: 0 tells callers so
------------------------------------------------------------------------- */

double BondParallel::equilibrium_distance(int /*i*/)
{
  return 0.0;
}

/* ---------------------------------------------------------------------- */

void BondParallel::write_restart(FILE *fp)
{
  int n = atom->nbondtypes;
  fwrite(&kn[1],sizeof(double),n,fp);
  fwrite(&kt[1],sizeof(double),n,fp);
  fwrite(&sigma_max[1],sizeof(double),n,fp);
  fwrite(&tau_max[1],sizeof(double),n,fp);
  fwrite(&rb[1],sizeof(double),n,fp);
  fwrite(&rb_factor[1],sizeof(double),n,fp);
  fwrite(&damp[1],sizeof(double),n,fp);
  fwrite(&kink_moment[1],sizeof(double),n,fp);
  fwrite(&kink_rotation[1],sizeof(double),n,fp);
  fwrite(&kink_soften[1],sizeof(double),n,fp);
}

/* ---------------------------------------------------------------------- */

void BondParallel::read_restart(FILE *fp)
{
  allocate();
  int n = atom->nbondtypes;
  double *arrays[10] = {kn,kt,sigma_max,tau_max,rb,rb_factor,damp,
                        kink_moment,kink_rotation,kink_soften};
  for (int a = 0; a < 10; a++) {
    if (comm->me == 0) {
      if (fread(&arrays[a][1],sizeof(double),n,fp) != (size_t) n)
        error->one(FLERR,"Bond parallel: truncated restart file");
    }
    MPI_Bcast(&arrays[a][1],n,MPI_DOUBLE,0,world);
  }
  for (int i = 1; i <= n; i++) setflag[i] = 1;
}

/* ---------------------------------------------------------------------- */

void BondParallel::write_data(FILE *fp)
{
  for (int i = 1; i <= atom->nbondtypes; i++) {
    if (rb_factor[i] > 0.0)
      fprintf(fp,"%d %g %g %g %g radius_factor %g damp %g",i,kn[i],kt[i],
              sigma_max[i],tau_max[i],rb_factor[i],damp[i]);
    else
      fprintf(fp,"%d %g %g %g %g radius %g damp %g",i,kn[i],kt[i],
              sigma_max[i],tau_max[i],rb[i],damp[i]);
    if (kink_moment[i] > 0.0)
      fprintf(fp," kink %g %g",kink_moment[i],kink_rotation[i]);
    if (kink_soften[i] > 0.0)
      fprintf(fp," kink_residual %.17g",1.0 - kink_soften[i]*kink_rotation[i]);
    fprintf(fp,"\n");
  }
}

/* ----------------------------------------------------------------------
   energy of one bond for compute bond/local: the stored loads of the
   bond between i and j (whichever holds it), fforce from the normal part
------------------------------------------------------------------------- */

double BondParallel::single(int type, double rsq, int i, int j, double &fforce)
{
  fforce = 0.0;
  if (type <= 0 || !fix_hist) return 0.0;
  int owner = i, m = find_slot(i,atom->tag[j],type);
  if (m < 0 && j < atom->nlocal) {
    owner = j;
    m = find_slot(j,atom->tag[i],type);
  }
  if (m < 0) return 0.0;
  double *h = fix_hist->slot(owner,m);
  double r = sqrt(rsq);
  double R = bond_radius(type,i,j);
  double A = M_PI*R*R;
  double J = 0.5*M_PI*R*R*R*R;
  double Fn = h[BPH_R0] > 0.0 ? kn[type]*A*(r - h[BPH_R0]) : 0.0;
  if (r > 0.0) fforce = -Fn/r;
  return 0.5*Fn*Fn/(kn[type]*A) + 0.5*dot3(&h[BPH_FT],&h[BPH_FT])/(kt[type]*A) +
    0.5*h[BPH_TWIST]*h[BPH_TWIST]/(kt[type]*J) +
    0.5*dot3(&h[BPH_MB],&h[BPH_MB])/(0.5*kn[type]*J);
}

/* ---------------------------------------------------------------------- */

double BondParallel::memory_usage()
{
  return 9.0*(atom->nbondtypes+1)*sizeof(double) +
    (double) (atom->nbondtypes+1)*(sizeof(TypeConst)+sizeof(DampCache)) +
    (double) (2*maxslots + maxuses)*sizeof(int) + (double) 3*maxmissing*sizeof(int);
}
