#pragma once
// Which instruction set the pair force kernel runs in, chosen at run time.
//
// The portable build compiles the kernel of a lane-capable contact law once per vector width:
// 2 doubles (SSE2, the x86-64 baseline; NEON on arm64), 4 (AVX2, x86-64-v3) and 8 (AVX-512,
// x86-64-v4). At start-up the widest one the processor supports is taken, so one binary uses
// the vector unit of whichever cluster node it lands on. Every width gives bitwise the same
// forces as the one-contact (scalar) kernel: the lanes do the scalar code's IEEE operations,
// and the build forbids fused multiply-adds (-ffp-contract=off).
#include <optional>
#include <string>
#include <vector>

namespace rheodem {

enum class KernelIsa { scalar, sse2, avx2, avx512 };

// Doubles per vector of each kernel (scalar: one contact at a time).
constexpr int lane_count(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::sse2: return 2;
    case KernelIsa::avx2: return 4;
    case KernelIsa::avx512: return 8;
    default: return 1;
  }
}

// "scalar", "sse2", "avx2", "avx512".
const char* kernel_isa_name(KernelIsa isa);
std::optional<KernelIsa> kernel_isa_from_name(const std::string& name);

// The kernels this build has and this processor can run, narrowest first (scalar always).
std::vector<KernelIsa> supported_kernel_isas();
// The widest of them.
KernelIsa best_kernel_isa();

struct ContactParams;
// What the pair kernel of these contact parameters runs with `isa`: "avx512 (8 contacts per
// vector)", ..., or "scalar (...)" with the reason where the law has no wide form.
std::string pair_kernel_description(const ContactParams& contact, KernelIsa isa);

}  // namespace rheodem
