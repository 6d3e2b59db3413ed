// The batched kernel's (cpp/batch/kernel.hpp) transcendental functions for one
// double: what a kernel lane computes, so that the scalar engine can round as the
// kernel does. Each is one lane of xsimd's function on the baseline vector type
// (SSE2 on x86-64, NEON on AArch64; xsimd's x86 targets agree bit for bit), with the
// kernel's rule for sin and cos of arguments beyond kTrigSafe (libm). Defined in
// kmath.cpp, so that xsimd stays out of the public headers.
#pragma once

namespace quadbench::kmath {

// The kernel's kTrigSafe: larger or non-finite arguments go to libm.
constexpr double kTrigSafe = 60.0;

void sincos(double x, double& s, double& c);
// Two sincos in one vector call (lanes are independent below kTrigSafe).
void sincos2(double x0, double x1, double& s0, double& c0, double& s1, double& c1);
double atan(double x);
double atan2(double y, double x);
double asin(double x);
double tanh(double x);

}  // namespace quadbench::kmath
