// The batched kernel for 64-bit ARM's NEON (2 lanes), every AArch64 CPU's baseline.
#include "batch/kernel.hpp"

namespace quadbench::batch {
void run_neon(const Job& job) { Lanes<xsimd::neon64>(job).run(); }
}  // namespace quadbench::batch
