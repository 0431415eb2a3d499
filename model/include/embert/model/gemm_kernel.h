// Which kernels run the model's matrix products: the linear layers on packed weights
// (nearly all of a step's work) and Eigen's attention products. Every kernel is compiled
// into every x86-64 binary and one is chosen at run time from the CPU (cpuid), so a binary
// built on one machine runs on an older one:
//   avx512   AVX-512F (+ FMA), 6 rows x 64 outputs of accumulators
//   avx2     AVX2 + FMA, 6 rows x 16 outputs (wider for short row tiles)
//   generic  portable C++ at the build's base instruction set (SSE2 on x86-64)
// In the linear layers avx512 and avx2 give the same bits (one fused multiply-add chain
// per output) and generic rounds each multiply and add separately; Eigen's attention
// products sum in a different order per instruction set. So a step's outputs differ across
// kernels by float rounding only (tests/model/gemm_kernel*_test.cc state the bounds).
//
// The choice is process-wide. The environment variable EMBERT_GEMM_KERNEL (avx512, avx2
// or generic) overrides the CPU's best kernel; it is read once, at the first product or
// Model::Load, whichever comes first. Thread-safe; changing the kernel while products run
// is allowed but a product may then mix kernels across its column panels.
#ifndef EMBERT_MODEL_GEMM_KERNEL_H_
#define EMBERT_MODEL_GEMM_KERNEL_H_

#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace embert::model {

enum class GemmKernel { kGeneric, kAvx2, kAvx512 };

// "generic", "avx2" or "avx512".
const char* GemmKernelName(GemmKernel kernel);

// The kernel of that name; INVALID_ARGUMENT listing the names for anything else.
absl::StatusOr<GemmKernel> ParseGemmKernel(std::string_view name);

// Whether this binary has the kernel and this CPU (and OS) can run it. generic: always.
bool GemmKernelAvailable(GemmKernel kernel);

// The available kernels, fastest first (generic last).
std::vector<GemmKernel> AvailableGemmKernels();

// The kernel products use now: the last SetGemmKernel's, else EMBERT_GEMM_KERNEL's, else
// the fastest available. An invalid EMBERT_GEMM_KERNEL falls back to the fastest here and
// is reported by GemmKernelFromEnvironment() (and so by Model::Load).
GemmKernel ActiveGemmKernel();

// EMBERT_GEMM_KERNEL's kernel, or the fastest available when it is unset or empty.
// INVALID_ARGUMENT for an unknown name, FAILED_PRECONDITION for a kernel this binary or
// CPU lacks; both messages name the variable and the available kernels.
absl::StatusOr<GemmKernel> GemmKernelFromEnvironment();

// Forces the kernel for the whole process (tests, benchmarks); FAILED_PRECONDITION, the
// kernel unchanged, if it is not available.
absl::Status SetGemmKernel(GemmKernel kernel);

}  // namespace embert::model

#endif  // EMBERT_MODEL_GEMM_KERNEL_H_
