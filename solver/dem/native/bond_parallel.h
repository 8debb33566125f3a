/* ----------------------------------------------------------------------
   demdoe - design-of-experiments optimisation for DEM machine studies
   Addition to LIGGGHTS-PUBLIC 3.8.0 (LAMMPS-derived DEM engine).

   This file is free software: you can redistribute it and/or modify it
   under the terms of the GNU General Public License as published by the
   Free Software Foundation, either version 2 of the License, or (at your
   option) any later version. It is distributed in the hope that it will
   be useful, but WITHOUT ANY WARRANTY; see the GNU General Public License
   (http://www.gnu.org/licenses) for details.

   Breakable parallel bond after Potyondy & Cundall (2004), in the
   incremental form of EDEM's Bonding V2.
------------------------------------------------------------------------- */

#ifdef BOND_CLASS

BondStyle(parallel,BondParallel)

#else

#ifndef LMP_BOND_PARALLEL_H
#define LMP_BOND_PARALLEL_H

#include <stdio.h>
#include "bond.h"

// x86-64 built by GCC: the bond loop with four-bond blocks is compiled for
// x86-64-v3 (AVX2, FMA) and chosen at run time (bond_parallel.cpp)
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define BP_DISPATCH 1
#else
#define BP_DISPATCH 0
#endif

namespace LAMMPS_NS {

// why a bond broke; stored in the bond's history and in the events file
enum {BP_INTACT = 0, BP_NORMAL = 1, BP_SHEAR = 2, BP_PARTNER_MISSING = 3,
      BP_KINK = 4};

class BondParallel : public Bond {
 public:
  BondParallel(class LAMMPS *);
  virtual ~BondParallel();
  virtual void init_style();
  virtual void compute(int, int);
  virtual void settings(int, char **);
  virtual void coeff(int, char **);
  virtual double equilibrium_distance(int);
  virtual void write_restart(FILE *);
  virtual void read_restart(FILE *);
  virtual void write_data(FILE *);
  virtual double single(int, double, int, int, double &);
  virtual int partner_missing(int, int);
  virtual double memory_usage();

 protected:
  // per bond type, from bond_coeff
  double *kn,*kt;          // stiffness per area, N/m^3
  double *sigma_max,*tau_max;   // strengths, Pa
  double *rb;              // bond radius, m (used when rb_factor <= 0)
  double *rb_factor;       // bond radius = rb_factor * min(r_i,r_j)
  double *damp;            // fraction of critical damping
  double *kink_moment;     // bending moment at which the tube kinks, N m (0 = never)
  double *kink_rotation;   // rotation past the kink at which it tears, rad
  double *kink_soften;     // kink moment lost per rad of hinge rotation, as a
                           // fraction of it: (1 - residual) / THETA, 1/rad

  // the bending moment a kinked hinge still carries after `theta` of
  // rotation: the kink moment, falling linearly to RHO of it at THETA
  double kink_cap(int type, double theta) const {
    const double t = theta < kink_rotation[type] ? theta : kink_rotation[type];
    return kink_moment[type]*(1.0 - kink_soften[type]*t);
  }

  class FixBondParallelHistory *fix_hist;
  char *events_file;       // where break events go, NULL = nowhere
  FILE *events;
  int events_pending;      // lines written since the last fflush
  // blocks: bonds four at a time where they allow it (default); scalar: one
  // at a time (the reference); baseline: the loop for any CPU (libm's fma),
  // even on x86-64-v3
  enum Kernel { KERNEL_BLOCKS, KERNEL_SCALAR, KERNEL_BASELINE } kernel;
#if BP_DISPATCH
  int cpu_v3;              // the CPU runs x86-64-v3 code: the loop with blocks
  void compute_list_v3(int);
#endif

  // per bond type, derived in init_style() from the coefficients: the
  // products compute() needs for every bond (fixed bond radius only)
  struct TypeConst {
    double R,A,J;          // bond radius, area, polar moment
    double knA,ktA;        // kn*A, kt*A
    double ktJ,knJ2;       // kt*J, 0.5*kn*J (twisting, bending)
    double invA,kRJ;       // 1/A, 2R/J (strength check, approximate)
  };
  TypeConst *tconst;
  // damping coefficients of the last bond of each type, keyed by the
  // masses and radii they were computed from (chains are monodisperse)
  struct DampCache {
    double mi,mj,ri,rj;
    double cn,ct,ctw,cb;
  };
  DampCache *dcache;
  // the constants the four-bond blocks use, per type, as vectors: read as
  // memory operands instead of a broadcast each (bond_parallel.cpp)
  struct BlockConst;
  BlockConst *bconst;
  void refresh_block_const(int);
  // slot of each bond-list entry in its owner's bond arrays, -1 for none:
  // searched when the list is rebuilt (or a run sets up), not every step
  int *slots;
  // entries n..n+3 as one block: not, with their atoms' rows gathered,
  // or as a chain of atoms a..a+4 (rows loaded whole)
  enum {BLOCK_NONE = 0, BLOCK_GATHER = 1, BLOCK_CHAIN = 2};
  int *blockable;
  int maxslots;
  int *uses;               // find_slots' count of entries per owner slot
  int maxuses;
  bigint slots_ncalls;     // neighbor->ncalls the slots were found at
  // bonds whose partner was not on this proc at the last reneighboring,
  // as (owner tag, partner tag, type), kept until compute() has asked all
  // procs whether the partner is gone or only beyond the ghost cutoff
  int nmissing,maxmissing;
  int *missing;
  bigint missing_ncalls;   // neighbor->ncalls when the list was last decided

  void allocate();
  void find_slots();
  inline void entry_broke(int);
  void compute_list(int);
  template <int BLOCKS> inline void compute_bonds(int);
  // the arrays one pass over the bond list reads, loaded once for all blocks
  struct PassArrays {
    int **bondlist;
    const double *x,*v,*omega,*radius,*rmass;   // per-atom rows (3 or 1 doubles)
    double *f,*torque;
    double **hist;
  };
  inline int block4(const PassArrays &, int, double);
  inline __attribute__((always_inline)) int block4_of(const PassArrays &, int, double,
                                                      const int);
  void derive_type_constants();
  void type_constants(int, double, TypeConst &) const;
  int find_slot(int, int, int);
  double bond_radius(int, int, int);
  void break_bond(int, int, int, int, double, double, const double *);
  void open_events();
  void tally(int, int, int, double, const double *, const double *);
  void resolve_missing();
};

}

#endif
#endif

/* ERROR/WARNING messages:

E: Bond style parallel requires atom attributes radius, rmass, omega, torque

Use atom_style hybrid granular bond.

E: Bond style parallel requires newton_bond on

The bond history is kept once, with the atom that stores the bond.

E: Bond style parallel requires ghost atoms store velocity

Use communicate single vel yes.

E: Bond parallel: bond partners on another proc beyond the ghost cutoff

With several procs a bond's partner must be a ghost atom of the proc
that stores the bond; otherwise the bond would break for a reason that
depends on the decomposition. Raise the ghost cutoff (communicate
single cutoff C) to more than the longest bond plus a margin.

E: Illegal bond_style parallel command

bond_style parallel [events FILE] [kernel blocks|scalar|baseline]

E: Incorrect args for bond coefficients

bond_coeff T kn kt sigma_max tau_max radius R | radius_factor L [damp B]
           [kink M THETA] [kink_residual RHO]

*/
