// The batched kernel for AVX2 (4 lanes); compiled with -mavx2. Without FMA, so that its
// results are those of the SSE2 and AVX-512 kernels bit for bit (xsimd's functions would
// use fused multiply-adds on an FMA target).
#include "batch/kernel.hpp"

namespace quadbench::batch {
void run_avx2(const Job& job) { run_kernel<xsimd::avx2>(job); }
}  // namespace quadbench::batch
