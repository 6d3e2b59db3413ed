// The batched kernel's vector numerics shared by its parts (kernel.hpp, kernel_rigid.hpp):
// sin and cos with the scalar engine's rule for wild arguments (model/kmath.hpp), and
// std::max, std::min and the clamp of the scalar code, NaN behaviour included. Templates
// on the vector type V = xsimd::batch<double, Arch>. Included only by kernel_*.cpp (through
// kernel.hpp); internal linkage, as kernel.hpp.
#pragma once

#include <xsimd/xsimd.hpp>

#include <cmath>

#include "batch/job.hpp"

namespace quadbench::batch {
namespace {

// xsimd's sin and cos reduce all lanes the same way (bit-identical results for a lane,
// whatever its neighbours) while every argument is below 20 pi; larger or non-finite
// arguments (a diverging lane's RK4 stage) are computed by libm, lane by lane.
constexpr double kTrigSafe = 60.0;

template <class V>
void sincos(const V& x, V& s, V& c) {
  constexpr int W = static_cast<int>(V::size);
  const auto wild = !(xsimd::abs(x) <= V(kTrigSafe));
  if (!xsimd::any(wild)) {
    const auto sc = xsimd::sincos(x);
    s = sc.first;
    c = sc.second;
    return;
  }
  alignas(64) double xs[W], ss[W], cc[W];
  x.store_aligned(xs);
  const V tame = xsimd::select(wild, V(0.0), x);
  const auto sc = xsimd::sincos(tame);
  sc.first.store_aligned(ss);
  sc.second.store_aligned(cc);
  for (int l = 0; l < W; ++l)
    if (!(std::abs(xs[l]) <= kTrigSafe)) {
      ss[l] = std::sin(xs[l]);
      cc[l] = std::cos(xs[l]);
    }
  s = V::load_aligned(ss);
  c = V::load_aligned(cc);
}

// std::max(a, b), std::min(a, b) and std::clamp, NaN behaviour included.
template <class V>
V max_of(const V& a, const V& b) {
  return xsimd::select(a < b, b, a);
}
template <class V>
V min_of(const V& a, const V& b) {
  return xsimd::select(b < a, b, a);
}
template <class V>
V clamp(const V& v, const V& lo, const V& hi) {
  return xsimd::select(v < lo, lo, xsimd::select(hi < v, hi, v));
}

}  // namespace
}  // namespace quadbench::batch
