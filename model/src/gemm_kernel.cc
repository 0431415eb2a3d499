// The run-time choice of the sgemm kernel (embert/model/gemm_kernel.h): cpuid, the
// EMBERT_GEMM_KERNEL override and the process-wide active kernel.
#include "embert/model/gemm_kernel.h"

#include <atomic>
#include <cstdlib>
#include <mutex>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "sgemm_tiles.h"

namespace embert::model {
namespace {

constexpr GemmKernel kFastestFirst[] = {GemmKernel::kAvx512, GemmKernel::kAvx2, GemmKernel::kGeneric};
constexpr char kEnvVar[] = "EMBERT_GEMM_KERNEL";

// whether the CPU and OS run the kernel's instructions (libgcc's cpuid checks the OS
// saves the ymm/zmm state too)
bool CpuRuns(GemmKernel kernel) {
#if defined(__x86_64__)
  switch (kernel) {
    case GemmKernel::kAvx512:
      // FMA too: Eigen's AVX-512 products are compiled with -mavx512f -mfma
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("fma");
    case GemmKernel::kAvx2:
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case GemmKernel::kGeneric:
      return true;
  }
  return false;
#else
  return kernel == GemmKernel::kGeneric;
#endif
}

std::string AvailableNames() {
  std::vector<std::string> names;
  for (GemmKernel k : AvailableGemmKernels()) names.emplace_back(GemmKernelName(k));
  return absl::StrJoin(names, ", ");
}

GemmKernel Fastest() { return AvailableGemmKernels().front(); }

// -1 until the first use reads the environment
std::atomic<int> g_active{-1};
std::once_flag g_env_once;

void InitFromEnvironment() {
  std::call_once(g_env_once, [] {
    const absl::StatusOr<GemmKernel> k = GemmKernelFromEnvironment();
    int expected = -1;
    g_active.compare_exchange_strong(expected, static_cast<int>(k.ok() ? *k : Fastest()));
  });
}

}  // namespace

const char* GemmKernelName(GemmKernel kernel) {
  switch (kernel) {
    case GemmKernel::kGeneric:
      return "generic";
    case GemmKernel::kAvx2:
      return "avx2";
    case GemmKernel::kAvx512:
      return "avx512";
  }
  return "unknown";
}

absl::StatusOr<GemmKernel> ParseGemmKernel(std::string_view name) {
  for (GemmKernel k : kFastestFirst) {
    if (name == GemmKernelName(k)) return k;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown GEMM kernel '", std::string(name), "' (expected avx512, avx2 or generic)"));
}

bool GemmKernelAvailable(GemmKernel kernel) { return sgemm::TilesOf(kernel) != nullptr; }

std::vector<GemmKernel> AvailableGemmKernels() {
  std::vector<GemmKernel> out;
  for (GemmKernel k : kFastestFirst) {
    if (GemmKernelAvailable(k)) out.push_back(k);
  }
  return out;
}

absl::StatusOr<GemmKernel> GemmKernelFromEnvironment() {
  const char* env = std::getenv(kEnvVar);
  if (env == nullptr || *env == '\0') return Fastest();
  const absl::StatusOr<GemmKernel> k = ParseGemmKernel(env);
  if (!k.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(kEnvVar, ": ", k.status().message(), "; this CPU runs ", AvailableNames()));
  }
  if (!GemmKernelAvailable(*k)) {
    return absl::FailedPreconditionError(absl::StrCat(kEnvVar, "=", env, ": this CPU or build lacks the ",
                                                      env, " kernel; it runs ", AvailableNames()));
  }
  return *k;
}

GemmKernel ActiveGemmKernel() {
  int k = g_active.load(std::memory_order_acquire);
  if (k < 0) {
    InitFromEnvironment();
    k = g_active.load(std::memory_order_acquire);
  }
  return static_cast<GemmKernel>(k);
}

absl::Status SetGemmKernel(GemmKernel kernel) {
  if (!GemmKernelAvailable(kernel)) {
    return absl::FailedPreconditionError(absl::StrCat("this CPU or build lacks the ", GemmKernelName(kernel),
                                                      " GEMM kernel; it runs ", AvailableNames()));
  }
  // the environment is still read once, so that it cannot later undo this
  InitFromEnvironment();
  g_active.store(static_cast<int>(kernel), std::memory_order_release);
  return absl::OkStatus();
}

namespace sgemm {

const TileTable* TilesOf(GemmKernel kernel) {
  if (!CpuRuns(kernel)) return nullptr;
  switch (kernel) {
    case GemmKernel::kGeneric:
      return &GenericTiles();
    case GemmKernel::kAvx2:
      return Avx2Tiles();
    case GemmKernel::kAvx512:
      return Avx512Tiles();
  }
  return nullptr;
}

}  // namespace sgemm
}  // namespace embert::model
