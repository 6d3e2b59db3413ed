// The scenario file's [[disturbance]] entries, summed: the paper's random sinusoid
// (three ways of drawing its random factor), constant forces, force impulses and
// Dryden gusts. Forces act as accelerations on the plant's own mass; gusts act
// through drag on the air-relative velocity, so they come out as wind, not force.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "sim/dryden.hpp"
#include "sim/random.hpp"
#include "sim/trajectory.hpp"

namespace quadbench {

enum class DrawMode { kPerAxisStep = 0, kSharedStep = 1, kOnce = 2 };

struct DisturbanceSpec {
  enum class Kind { kPaper, kForce, kImpulse, kGust } kind = Kind::kPaper;
  // paper: d = amplitude sin(frequency t) r (m/s^2), r ~ U[0, 1) per draw mode
  double amplitude = 0.0, frequency = 0.0;
  DrawMode draw = DrawMode::kPerAxisStep;
  // force, impulse: a force in N; impulse: over [start, start + duration)
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  double start = 0.0, duration = 0.0;
  // gust: Dryden intensities (m/s) and length scales (m) along the wind axes (u, v, w),
  // plus a mean wind (m/s). The filters' airspeed is `airspeed` (m/s) if > 0, else the
  // air-relative speed of the reference path |v_ref - mean_wind|, at least min_airspeed.
  Eigen::Vector3d intensity = Eigen::Vector3d::Zero();
  Eigen::Vector3d length_scale = Eigen::Vector3d::Ones();
  double airspeed = 0.0, min_airspeed = 1.0;
  Eigen::Vector3d mean_wind = Eigen::Vector3d::Zero();
};

struct DisturbanceSample {
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  // m/s^2, added to ddx, ddy, ddz
  Eigen::Vector3d wind = Eigen::Vector3d::Zero();   // m/s, the air's velocity (acts via drag)
};

// One per run; sample(t) once per control step, in order. Gusts are drawn in the wind axes
// (u along the mean wind's horizontal direction, or without one along the path's horizontal
// velocity, else world x; w up; v = w x u) and turned into the world frame; their airspeed
// comes from `ref`, the run's reference (the planned path, the same for every law, so the
// gust field does not depend on the law that flies it). Random streams: the
// first paper entry draws from mt19937_64(seed) exactly as the paper's robust
// scenario always has (so its results stay bit-identical); every other random
// entry i draws from its own stream, stream_seed(seed, 100 + i).
class DisturbanceSet {
 public:
  DisturbanceSet(const std::vector<DisturbanceSpec>& specs, double plant_mass, double dt,
                 std::uint64_t seed, const Reference* ref = nullptr);
  DisturbanceSample sample(double t);
  bool empty() const { return entries_.empty(); }

 private:
  struct Entry {
    DisturbanceSpec spec;
    std::unique_ptr<Stream> stream;
    std::unique_ptr<DrydenGust> gust;
    Eigen::Vector3d r_once = Eigen::Vector3d::Zero();
  };
  std::vector<Entry> entries_;
  double mass_;
  const Reference* ref_;
};

}  // namespace quadbench
