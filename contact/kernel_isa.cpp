#include "contact/kernel_isa.hpp"

#include "contact/contact_law.hpp"

namespace rheodem {

const char* kernel_isa_name(KernelIsa isa) {
  switch (isa) {
    case KernelIsa::sse2: return "sse2";
    case KernelIsa::avx2: return "avx2";
    case KernelIsa::avx512: return "avx512";
    default: return "scalar";
  }
}

std::optional<KernelIsa> kernel_isa_from_name(const std::string& name) {
  for (KernelIsa isa : {KernelIsa::scalar, KernelIsa::sse2, KernelIsa::avx2, KernelIsa::avx512})
    if (name == kernel_isa_name(isa)) return isa;
  return std::nullopt;
}

std::vector<KernelIsa> supported_kernel_isas() {
  std::vector<KernelIsa> isas{KernelIsa::scalar};
#if RHEODEM_LANES
  isas.push_back(KernelIsa::sse2);  // two lanes: SSE2 is part of x86-64, NEON of arm64
#if RHEODEM_X86_KERNELS
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2")) isas.push_back(KernelIsa::avx2);
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") &&
      __builtin_cpu_supports("avx512bw"))
    isas.push_back(KernelIsa::avx512);
#endif
#endif
  return isas;
}

KernelIsa best_kernel_isa() {
  static const KernelIsa best = supported_kernel_isas().back();
  return best;
}

std::string pair_kernel_description(const ContactParams& contact, KernelIsa isa) {
  const bool lanes = select_contact_law(contact, [](auto law) { return decltype(law)::lanes; });
  if (!lanes)
    return "scalar (one contact at a time: the hysteretic normal law, rolling and torsion have no wide form)";
  if (isa == KernelIsa::scalar) return "scalar (one contact at a time)";
  return std::string(kernel_isa_name(isa)) + " (" + std::to_string(lane_count(isa)) + " contacts per vector)";
}

}  // namespace rheodem
