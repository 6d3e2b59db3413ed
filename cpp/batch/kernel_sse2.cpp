// The batched kernel for SSE2 (2 lanes), the baseline of every x86-64 CPU.
#include "batch/kernel.hpp"

namespace quadbench::batch {
void run_sse2(const Job& job) { run_kernel<xsimd::sse2>(job); }
}  // namespace quadbench::batch
