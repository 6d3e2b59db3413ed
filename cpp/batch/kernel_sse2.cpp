// The batched kernel for SSE2 (2 lanes), the baseline of every x86-64 CPU.
#include "batch/kernel.hpp"

namespace quadbench::batch {
void run_sse2(const Job& job) { Lanes<xsimd::sse2>(job).run(); }
void run_sse2_tail(const Job& job, Tail& tail) { Lanes<xsimd::sse2>(job).run_tail(tail); }
}  // namespace quadbench::batch
