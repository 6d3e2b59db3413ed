// Reference trajectories beyond the paper's spiral: circle, figure eight, set-point
// steps and interpolated waypoints, each with analytic first and second derivatives.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <vector>

#include "sim/trajectory.hpp"

namespace quadbench {

// x = r cos(w t), y = r sin(w t), z = height, psi = 0.
class CircleReference final : public Reference {
 public:
  CircleReference(double radius, double omega, double height)
      : r_(radius), w_(omega), h_(height) {}
  ReferenceSample at(double t) const override;

 private:
  double r_, w_, h_;
};

// The lemniscate of Gerono, a figure eight through the origin:
// x = a sin(w t), y = (a / 2) sin(2 w t), z = height, psi = 0.
class LemniscateReference final : public Reference {
 public:
  LemniscateReference(double size, double omega, double height)
      : a_(size), w_(omega), h_(height) {}
  ReferenceSample at(double t) const override;

 private:
  double a_, w_, h_;
};

// Set-point changes: start until the first step's time, then each step's position
// and yaw from its time on. Derivatives are zero (a step is what the laws see).
struct SetPoint {
  double t = 0.0;  // s, when this set-point starts
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();
  double psi = 0.0;
};

class StepReference final : public Reference {
 public:
  // steps: times strictly increasing (validated by the caller).
  StepReference(SetPoint start, std::vector<SetPoint> steps)
      : start_(start), steps_(std::move(steps)) {}
  ReferenceSample at(double t) const override;

 private:
  SetPoint start_;
  std::vector<SetPoint> steps_;
};

// A cubic spline through waypoints (t_i; x, y, z, psi), one per coordinate, with
// zero velocity at the first and last waypoint (the vehicle starts and ends at
// rest): C2, so the laws' second derivatives are continuous, and every waypoint
// is passed exactly at its time. Before the first and after the last time the
// reference holds that waypoint.
class WaypointReference final : public Reference {
 public:
  // rows: n >= 2 waypoints [t, x, y, z, psi], t strictly increasing (validated by the caller).
  explicit WaypointReference(const std::vector<std::array<double, 5>>& rows);
  ReferenceSample at(double t) const override;

 private:
  std::vector<double> t_;
  // Per coordinate c (x, y, z, psi): values y_[c][i] and second derivatives m_[c][i]
  // at the knots; between knots the cubic follows from them.
  std::array<std::vector<double>, 4> y_, m_;
};

// Any reference flown from rest by time warping: p(s(t)) with the smootherstep speed
// s'(t) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t / T, so that
//   s(t) = T (2.5 tau^4 - 3 tau^5 + tau^6) for t < T,  s(t) = t - T / 2 from T on;
// s' and s'' are 0 at t = 0 (the vehicle starts at rest on the start point) and s' = 1,
// s'' = 0 at T, where the acceleration stays continuous. Velocity p'(s) s', acceleration
// p''(s) s'^2 + p'(s) s'' (the wrapped sample's acc is p''); yaw likewise. From T on the
// wrapped reference's sample at t - T / 2 is returned unchanged.
class RampedReference final : public Reference {
 public:
  // ramp: T > 0 s (validated by the caller; T = 0 means no wrapper at all).
  RampedReference(std::shared_ptr<const Reference> inner, double ramp)
      : inner_(std::move(inner)), T_(ramp) {}
  ReferenceSample at(double t) const override;

 private:
  std::shared_ptr<const Reference> inner_;
  double T_;
};

}  // namespace quadbench
