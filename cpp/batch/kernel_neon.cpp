// The batched kernel for 64-bit ARM's NEON (2 lanes), every AArch64 CPU's baseline.
// xsimd's fma and fms for neon64 are fused (vfmaq_f64) wherever __ARM_FEATURE_FMA is
// defined, i.e. on every AArch64 compiler, and its sin, cos, atan and tanh polynomials
// call them; the x86 kernels' xsimd targets have no fused fma and round each product
// and sum. Without the macro xsimd uses its generic x * y + z, which -ffp-contract=off
// keeps unfused: the NEON kernel then rounds as the x86 ones do.
#undef __ARM_FEATURE_FMA
#include "batch/kernel.hpp"

namespace quadbench::batch {
void run_neon(const Job& job) { run_kernel<xsimd::neon64>(job); }
}  // namespace quadbench::batch
