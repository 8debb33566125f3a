/* ----------------------------------------------------------------------
   demdoe - design-of-experiments optimisation for DEM machine studies
   Addition to LIGGGHTS-PUBLIC 3.8.0 (LAMMPS-derived DEM engine).

   This file is free software: you can redistribute it and/or modify it
   under the terms of the GNU General Public License as published by the
   Free Software Foundation, either version 2 of the License, or (at your
   option) any later version. It is distributed in the hope that it will
   be useful, but WITHOUT ANY WARRANTY; see the GNU General Public License
   (http://www.gnu.org/licenses) for details.

   Quadratic air drag on each sphere, in still air or in the updraft a
   flail rotor draws up from the ground beneath it.
------------------------------------------------------------------------- */

#ifdef FIX_CLASS

FixStyle(air/drag,FixAirDrag)

#else

#ifndef LMP_FIX_AIR_DRAG_H
#define LMP_FIX_AIR_DRAG_H

#include "fix.h"

namespace LAMMPS_NS {

class FixAirDrag : public Fix {
 public:
  FixAirDrag(class LAMMPS *, int, char **);
  int setmask();
  void setup(int);
  void post_force(int);
  double compute_vector(int);

 private:
  double c;                  // F = c |w| w, w = air velocity - sphere velocity
  double updraft;            // air speed (up) under the rotor, 0: still air
  double radius, axis_x, axis_z;   // the rotor's tip circle (axis along y)
  double total[3], total_all[3];   // drag on the group this step
  int total_summed;
};

}

#endif
#endif

/* ERROR/WARNING messages:

E: Illegal fix air/drag command

fix ID group air/drag C [updraft U R XA ZA]: C > 0 (kg/m); under the circle
of radius R about the axis (x = XA, z = ZA, along y), below it, the air
rises at U >= 0 (m/s).

*/
