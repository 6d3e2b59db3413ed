#include "model/kmath.hpp"

#include <cmath>

#if defined(__x86_64__) || defined(_M_X64) || defined(__aarch64__) || defined(_M_ARM64)
#define QUADBENCH_KMATH_XSIMD 1
#endif

#if QUADBENCH_KMATH_XSIMD
#if defined(__aarch64__)
// As kernel_neon.cpp: xsimd's NEON functions without fused multiply-add, so that
// they round as the kernel's do.
#undef __ARM_FEATURE_FMA
#endif
#include <xsimd/xsimd.hpp>
#endif

namespace quadbench::kmath {

#if QUADBENCH_KMATH_XSIMD

namespace {

#if defined(__x86_64__) || defined(_M_X64)
using Arch = xsimd::sse2;
#else
using Arch = xsimd::neon64;
#endif
using V = xsimd::batch<double, Arch>;
static_assert(V::size == 2, "kmath packs two arguments per call");

inline bool tame(double x) { return std::abs(x) <= kTrigSafe; }

}  // namespace

void sincos2(double x0, double x1, double& s0, double& c0, double& s1, double& c1) {
  const bool t0 = tame(x0), t1 = tame(x1);
  // kernel.hpp's sincos: a wild lane is computed by libm, the vector call sees 0 there.
  alignas(16) double xs[2] = {t0 ? x0 : 0.0, t1 ? x1 : 0.0}, ss[2], cc[2];
  const auto sc = xsimd::sincos(V::load_aligned(xs));
  sc.first.store_aligned(ss);
  sc.second.store_aligned(cc);
  s0 = t0 ? ss[0] : std::sin(x0);
  c0 = t0 ? cc[0] : std::cos(x0);
  s1 = t1 ? ss[1] : std::sin(x1);
  c1 = t1 ? cc[1] : std::cos(x1);
}

void sincos(double x, double& s, double& c) {
  double s1, c1;
  sincos2(x, 0.0, s, c, s1, c1);
}

double atan(double x) { return xsimd::atan(V(x)).get(0); }
double atan2(double y, double x) { return xsimd::atan2(V(y), V(x)).get(0); }
double asin(double x) { return xsimd::asin(V(x)).get(0); }
double tanh(double x) { return xsimd::tanh(V(x)).get(0); }

#else  // no batched kernel on this architecture: libm

void sincos2(double x0, double x1, double& s0, double& c0, double& s1, double& c1) {
  s0 = std::sin(x0);
  c0 = std::cos(x0);
  s1 = std::sin(x1);
  c1 = std::cos(x1);
}
void sincos(double x, double& s, double& c) {
  s = std::sin(x);
  c = std::cos(x);
}
double atan(double x) { return std::atan(x); }
double atan2(double y, double x) { return std::atan2(y, x); }
double asin(double x) { return std::asin(x); }
double tanh(double x) { return std::tanh(x); }

#endif

}  // namespace quadbench::kmath
