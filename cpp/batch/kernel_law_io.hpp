// What a law's lane code (cpp/batch/lanes/*.hpp) sees of the batched kernel (kernel.hpp):
// its inputs for one step of W lanes, its output, and its own fields - each lane's
// integrators, filters and constants, which the law lays out itself from field 0 of the
// law's region (kLaw.., kLawFields of them) - and the candidates' gains.
//
// A lane law is a class template on the instruction set with
//   enum : int { ..., kCount };                  // its fields, kCount <= kLawFields
//   static void init(const LawInit& in);         // a lane's constants when it starts a row
//   static LawOut<V> step(LawIO<Arch>& io, const LawIn<V>& in);   // one step of W lanes
// and its step must be the scalar law's ControlRun::step, operation for operation, so that
// the engines agree bit for bit (tests/python/test_batched.py). Included only by
// kernel_*.cpp (through kernel.hpp); internal linkage, as kernel.hpp.
#pragma once

#include <xsimd/xsimd.hpp>

#include <cstddef>

#include "batch/job.hpp"
#include "batch/kernel_fields.hpp"

namespace quadbench::batch {
namespace {

// The reference sample at each lane's step (ReferenceSample, with psi's sine and cosine).
template <class V>
struct Ref {
  V pos[3], vel[3], acc[3], psi, dpsi, ddpsi, spsi, cpsi;
};

// U1..U4 before mixing and the commanded attitude (ControlOutput).
template <class V>
struct LawOut {
  V U[4], phi_d, theta_d;
};

// ControlInput and ControlContext for W lanes.
template <class V, class M>
struct LawIn {
  const V* s;               // the measured state (12)
  const Trig<V>& trig;      // its attitude's sines and cosines
  const Ref<V>& r;          // the reference
  const V& wr_prev;         // the previous step's Wr (ControlInput::wr_prev)
  const V* w_prev;          // the rotors' speeds (ControlInput::w_prev, 4)
  const M& first;           // the lanes at their step 0
  const ModelConsts<V>& mc;  // the model the laws assume and the outer loop's limits
  const Job& job;           // dt, per_axis, exact_rates, rigid
};

// A lane's start: its row's gains and setup, and where its law's fields go.
struct LawInit {
  const double* gains;      // the row's n_params gains
  const double* consts;     // its lane constants (lane_consts.hpp), or null: none
  std::size_t per_axis;     // gains per axis (a uniform spec), else 0
  double dt, corner_scale;  // the control step; the readings' corner unit (ControlContext)
  const Setup* setup;       // the row's scenario and seed
  double* field0;           // the law's field 0 of this lane; field i at field0[i * stride]
  int stride;

  void set(int i, double v) const { field0[static_cast<std::ptrdiff_t>(i) * stride] = v; }
  // FilteredDerivative(corner, dt)'s coefficients into fields c1 and c2.
  void filter_coeffs(int c1, int c2, double corner) const {
    set(c1, 2.0 * corner / (2.0 + corner * dt));
    set(c2, (2.0 - corner * dt) / (2.0 + corner * dt));
  }
};

// A law's fields and the candidates' gains, for W lanes.
template <class Arch>
class LawIO {
 public:
  using V = xsimd::batch<double, Arch>;
  using M = xsimd::batch_bool<double, Arch>;
  static constexpr int W = static_cast<int>(V::size);

  LawIO(double (*fields)[W], std::size_t per_axis) : f_(fields), per_axis_(per_axis) {}

  V ld(int i) const { return V::load_aligned(f_[kLaw + i]); }
  void st(int i, const V& v) { v.store_aligned(f_[kLaw + i]); }
  V gain(int i) const { return V::load_aligned(f_[kGain + i]); }
  V gain(int axis, int i) const { return gain(axis * static_cast<int>(per_axis_) + i); }

  // FilteredDerivative::update with output field y and previous input field u:
  // y = c1 (x - x_prev) + c2 y, 0 on a lane's first step.
  V filter(int y, int u, const V& c1, const V& c2, const V& x, const M& first) {
    const V out = xsimd::select(first, V(0.0), c1 * (x - ld(u)) + c2 * ld(y));
    st(y, out);
    st(u, x);
    return out;
  }

 private:
  double (*f_)[W];
  std::size_t per_axis_;
};

}  // namespace
}  // namespace quadbench::batch
