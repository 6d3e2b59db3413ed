// The batched kernel for AVX2 with FMA (4 lanes); compiled with -mavx2 -mfma.
#include "batch/kernel.hpp"

namespace quadbench::batch {
void run_avx2(const Job& job) { Lanes<xsimd::fma3<xsimd::avx2>>(job).run(); }
}  // namespace quadbench::batch
