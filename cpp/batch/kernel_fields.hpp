// The batched kernel's per-lane storage (kernel.hpp): each candidate's fields as aligned rows
// of W doubles, with the loads, stores and filters that the laws (kernel_laws.hpp) and the
// loop share, and the angles' sines and cosines that the laws and the plants take. Included
// only by kernel_*.cpp (through kernel.hpp); internal linkage, as kernel.hpp.
#pragma once

#include <xsimd/xsimd.hpp>

#include "batch/job.hpp"
#include "batch/kernel_math.hpp"

namespace quadbench::batch {
namespace {

// Per-lane fields, each an aligned row of W doubles.
enum Field : int {
  kS = 0,            // 12 plant states
  kRotor = 12,       // 4 rotor speeds (featured: rotor lag)
  kWrPrev = 16,      // the previous step's Wr
  kStep = 17,        // the lane's step k, as a double
  kItse, kPeakThrust, kPeakSpeed, kDevSq, kEnergy, kThreshold,
  kXi = 24,          // 6 integrals of e (axis laws)
  kEPrev = 30,       // 6 previous e
  kFy = 36,          // 6 filter outputs (axis laws: de; geo: 0, 1 d, 2, 3 dd)
  kFu = 42,          // 6 filter previous inputs
  kC1 = 48,          // 6 filter coefficients c1 (axis laws: per axis; geo: phi, theta)
  kC2 = 54,          // 6 filter coefficients c2
  kAy = 60,          // 4 attitude command filters: d phi, dd phi, d theta, dd theta
  kAu = 64,          // 4 their previous inputs
  kGain = 68,        // up to 36 gains (axis laws: axis * per_axis + i; geo: 14)
  kHeld = 104,       // 12: the sensors' held view
  kQuat = 116,       // 4: the rigid body's attitude quaternion (w, x, y, z)
  kOmega = 120,      // 3: the rigid body's body rates
  kDbY = 123,        // 3 filter outputs: geo's desired body rates' derivative (rigid body)
  kDbU = 126,        // 3 their previous inputs
  kFields = 129
};

// Sines and cosines of phi, theta, psi (AngleTrig, plant.hpp).
template <class V>
struct Trig {
  V sphi, cphi, sth, cth, spsi, cpsi;
};

template <class V>
Trig<V> trig_of(const V* s) {
  Trig<V> t;
  sincos(s[3], t.sphi, t.cphi);
  sincos(s[4], t.sth, t.cth);
  sincos(s[5], t.spsi, t.cpsi);
  return t;
}

// What the plant holds over one step (PlantInput).
template <class V>
struct Input {
  V U[4], wr, dist[3];
};

template <class Arch>
class LaneFields {
 public:
  using V = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;
  static constexpr int W = static_cast<int>(V::size);

 protected:
  explicit LaneFields(const Job& job) : j_(job) {}

  V ld(int f) const { return V::load_aligned(f_[f]); }
  void st(int f, const V& v) { v.store_aligned(f_[f]); }

  // FilteredDerivative::update: y = c1 (u - u_prev) + c2 y, 0 on a lane's first step.
  V filter(int y_field, int u_field, const V& c1, const V& c2, const V& u, const M& first) {
    const V y = xsimd::select(first, V(0.0), c1 * (u - ld(u_field)) + c2 * ld(y_field));
    st(y_field, y);
    st(u_field, u);
    return y;
  }

  const Job& j_;
  alignas(64) double f_[kFields][W] = {};
};

}  // namespace
}  // namespace quadbench::batch
