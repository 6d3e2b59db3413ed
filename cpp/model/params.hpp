// Table 1 of the paper: the nominal quadcopter.
#pragma once

namespace quadbench {

struct QuadParams {
  double m = 5.2;       // kg, the nominal mass the controllers assume
  double g = 9.81;      // m/s^2
  double Jxx = 3.8e-3;  // kg m^2
  double Jyy = 3.8e-3;  // kg m^2
  double Jzz = 7.1e-3;  // kg m^2
  double l = 0.32;      // m, arm length
  double Jr = 6e-5;     // kg m^2, rotor inertia
  double kt = 3.13e-5;  // thrust coefficient, N s^2
  double km = 7.5e-7;   // drag (yaw-moment) coefficient, N m s^2
};

}  // namespace quadbench
