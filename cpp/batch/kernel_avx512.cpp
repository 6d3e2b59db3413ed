// The batched kernel for AVX-512F (8 lanes); compiled with -mavx512f.
#include "batch/kernel.hpp"

namespace quadbench::batch {
void run_avx512(const Job& job) { Lanes<xsimd::avx512f>(job).run(); }
}  // namespace quadbench::batch
