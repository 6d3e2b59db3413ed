// Reference trajectories. The spiral of Eq. 67 is the paper's; others can be
// added by deriving from Reference.
#pragma once

#include <Eigen/Core>

#include "control/reference_sample.hpp"

namespace quadbench {

class Reference {
 public:
  virtual ~Reference() = default;
  virtual ReferenceSample at(double t) const = 0;
};

// Eq. 67: xd = r cos(w t), yd = r sin(w t), zd = c t, psi_d = 0,
// with r = 5 m, w = 0.25 pi rad/s, c = 1 m/s.
class SpiralReference final : public Reference {
 public:
  SpiralReference(double radius = 5.0, double omega = 0.25 * 3.14159265358979323846,
                  double climb = 1.0)
      : r_(radius), w_(omega), c_(climb) {}
  ReferenceSample at(double t) const override;

 private:
  double r_, w_, c_;
};

// A fixed point with fixed yaw: hover tests and set-point regulation.
class HoverReference final : public Reference {
 public:
  explicit HoverReference(Eigen::Vector3d pos, double psi = 0.0) : pos_(pos), psi_(psi) {}
  ReferenceSample at(double) const override {
    ReferenceSample ref;
    ref.pos = pos_;
    ref.vel.setZero();
    ref.acc.setZero();
    ref.psi = psi_;
    return ref;
  }

 private:
  Eigen::Vector3d pos_;
  double psi_;
};

}  // namespace quadbench
