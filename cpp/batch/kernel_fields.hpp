// The batched kernel's per-lane storage (kernel.hpp): each candidate's fields as aligned rows
// of W doubles, with the loop's loads and stores (the laws' own: kernel_law_io.hpp), and the
// angles' sines and cosines that the laws and the plants take. Included
// only by kernel_*.cpp (through kernel.hpp); internal linkage, as kernel.hpp.
#pragma once

#include <xsimd/xsimd.hpp>

#include <initializer_list>

#include "batch/job.hpp"
#include "batch/kernel_math.hpp"

namespace quadbench::batch {
namespace {

// Per-lane fields, each an aligned row of W doubles: the loop's, the row's constants and
// gains, then the law's own region, which each lane law lays out (kernel_law_io.hpp).
enum Field : int {
  kS = 0,            // 12 plant states
  kRotor = 12,       // 4 rotor speeds (featured: rotor lag)
  kWrPrev = 16,      // the previous step's Wr
  kStep = 17,        // the lane's step k, as a double
  kItse, kPeakThrust, kPeakSpeed, kDevSq, kEnergy, kThreshold,
  kHeld = 24,        // 12: the sensors' held view
  kQuat = 36,        // 4: the rigid body's attitude quaternion (w, x, y, z)
  kOmega = 40,       // 3: the rigid body's body rates
  kWPrev = 43,       // 4: the previous step's allocated rotor speeds (ControlInput::w_prev)
  // The lane's setup's constants (Setup, job.hpp), as each lane's row flies its own:
  kPlant = 47,       // kPlantCount: the plant's (PlantConsts' order)
  kModel = 70,       // kModelCount: the laws' (ModelConsts' order)
  kGain = 85,        // up to kMaxGains: the row's gains
  kLaw = 133,        // kLawFields: the law's own (its lane file's layout)
  kFields = 197
};
constexpr int kLawFields = 64;
static_assert(kGain + static_cast<int>(kMaxGains) == kLaw && kLaw + kLawFields == kFields);

// One lane's plant constants per lane, with the products and reciprocals the scalar code
// computes from them (the same doubles, so the same results).
template <class V>
struct PlantConsts {
  V mass, inv_mass, g, Jxx, Jyy, Jzz, Jr, kt, km, l, inv_J[3], dyz, dzx, dxy, lkt, hover,
      drag[3], tau, cap;
};
constexpr int kPlantCount = 23;
// The laws' model constants and outer-loop settings.
template <class V>
struct ModelConsts {
  V g, m, Jxx, Jyy, Jzz, Jr, dyz, dzx, dxy, tilt, tan_tilt, floor, kt, km, l;
};
constexpr int kModelCount = 15;
static_assert(kPlant + kPlantCount == kModel && kModel + kModelCount == kGain);

// inputs_from_speeds_squared (mixing.cpp); w2.sum() as Eigen sums four doubles.
template <class V>
void inputs_from(const PlantConsts<V>& p, const V* w2, V* U) {
  U[0] = p.kt * ((w2[0] + w2[2]) + (w2[1] + w2[3]));
  U[1] = p.lkt * (w2[3] - w2[1]);
  U[2] = p.lkt * (w2[2] - w2[0]);
  U[3] = p.km * (w2[1] + w2[3] - w2[0] - w2[2]);
}

// The constants of PlantConsts and ModelConsts of a setup, in their order.
inline void plant_values(const Setup& s, double* v) {
  const Consts& p = s.plant;
  const double vals[kPlantCount] = {s.mass, 1.0 / s.mass, p.g, p.Jxx, p.Jyy, p.Jzz, p.Jr,
                                    p.kt, p.km, p.l, 1.0 / p.Jxx, 1.0 / p.Jyy, 1.0 / p.Jzz,
                                    p.Jyy - p.Jzz, p.Jzz - p.Jxx, p.Jxx - p.Jyy, p.l * p.kt,
                                    s.mass * p.g, s.drag[0], s.drag[1], s.drag[2], s.motor_tau,
                                    s.max_rotor_speed * s.max_rotor_speed};
  for (int i = 0; i < kPlantCount; ++i) v[i] = vals[i];
}
inline void model_values(const Setup& s, double* v) {
  const Consts& p = s.model;
  const double vals[kModelCount] = {p.g, p.m, p.Jxx, p.Jyy, p.Jzz, p.Jr, p.Jyy - p.Jzz,
                                    p.Jzz - p.Jxx, p.Jxx - p.Jyy, s.tilt_limit, s.tan_tilt,
                                    s.thrust_floor, p.kt, p.km, p.l};
  for (int i = 0; i < kModelCount; ++i) v[i] = vals[i];
}

// Sines and cosines of phi, theta, psi (AngleTrig, plant.hpp).
template <class V>
struct Trig {
  V sphi, cphi, sth, cth, spsi, cpsi;
};

template <class V>
void trig_into(const V* s, Trig<V>& t) {  // in place: no copy of the six vectors
  sincos(s[3], t.sphi, t.cphi);
  sincos(s[4], t.sth, t.cth);
  sincos(s[5], t.spsi, t.cpsi);
}
template <class V>
Trig<V> trig_of(const V* s) {
  Trig<V> t;
  trig_into(s, t);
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

  // The lanes' constants (fields kPlant.., kModel..) as vectors, loaded in place.
  void load(PlantConsts<V>& c) const {
    int f = kPlant;
    for (V* v : {&c.mass, &c.inv_mass, &c.g, &c.Jxx, &c.Jyy, &c.Jzz, &c.Jr, &c.kt, &c.km, &c.l,
                 &c.inv_J[0], &c.inv_J[1], &c.inv_J[2], &c.dyz, &c.dzx, &c.dxy, &c.lkt,
                 &c.hover, &c.drag[0], &c.drag[1], &c.drag[2], &c.tau, &c.cap})
      *v = ld(f++);
  }
  void load(ModelConsts<V>& c) const {
    int f = kModel;
    for (V* v : {&c.g, &c.m, &c.Jxx, &c.Jyy, &c.Jzz, &c.Jr, &c.dyz, &c.dzx, &c.dxy, &c.tilt,
                 &c.tan_tilt, &c.floor, &c.kt, &c.km, &c.l})
      *v = ld(f++);
  }
  void st(int f, const V& v) { v.store_aligned(f_[f]); }

  const Job& j_;
  alignas(64) double f_[kFields][W] = {};
};

}  // namespace
}  // namespace quadbench::batch
