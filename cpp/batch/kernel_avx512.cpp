// The batched kernel for AVX-512F (8 lanes); compiled with -mavx512f.
#include "batch/kernel.hpp"

namespace quadbench::batch {
void run_avx512(const Job& job) { run_kernel<xsimd::avx512f>(job); }
}  // namespace quadbench::batch
