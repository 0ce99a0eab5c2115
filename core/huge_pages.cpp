#include "core/huge_pages.hpp"

#include <gnu/libc-version.h>
#include <malloc.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>

namespace rheodem {

namespace {

constexpr const char* kTunable = "glibc.malloc.hugetlb";

// The kernel's transparent-huge-page mode: the bracketed word of "always [madvise] never".
std::string kernel_thp_mode() {
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  if (!std::getline(in, line)) return "unavailable";
  const auto open = line.find('['), close = line.find(']');
  if (open == std::string::npos || close == std::string::npos || close < open) return "unavailable";
  return line.substr(open + 1, close - open - 1);
}

bool glibc_has_tunable() {
  int major = 0, minor = 0;
  return std::sscanf(gnu_get_libc_version(), "%d.%d", &major, &minor) == 2 && (major > 2 || minor >= 35);
}

std::string tunables() {
  const char* t = std::getenv("GLIBC_TUNABLES");
  return t ? t : "";
}

bool opted_out() {
  const char* e = std::getenv("RHEODEM_HUGE_PAGES");
  return e && std::string(e) == "0";
}

}  // namespace

void reexec_with_huge_pages(char** argv) {
  const std::string current = tunables();
  if (opted_out() || current.find(kTunable) != std::string::npos) return;
  if (!glibc_has_tunable() || kernel_thp_mode() != "madvise") return;
  const std::string wanted = (current.empty() ? "" : current + ":") + kTunable + "=1";
  if (setenv("GLIBC_TUNABLES", wanted.c_str(), 1) != 0) return;
  execv("/proc/self/exe", argv);
  // Only reached when the exec failed: run on as we are, with the environment as it was.
  if (current.empty())
    unsetenv("GLIBC_TUNABLES");
  else
    setenv("GLIBC_TUNABLES", current.c_str(), 1);
}

void keep_freed_memory() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
}

std::string huge_pages_state() {
  const std::string mode = kernel_thp_mode();
  if (mode == "always") return "always (kernel)";
  if (mode != "madvise") return "off (kernel: " + mode + ")";
  if (!glibc_has_tunable()) return std::string("off (glibc ") + gnu_get_libc_version() + " has no " + kTunable + ")";
  // GLIBC_TUNABLES is a ':'-separated list of key=value.
  const std::string t = tunables(), key = std::string(kTunable) + "=";
  const auto at = t.find(key);
  if (at == std::string::npos) return opted_out() ? "off (RHEODEM_HUGE_PAGES=0)" : "off";
  const auto end = t.find(':', at);
  const std::string setting = t.substr(at, end == std::string::npos ? std::string::npos : end - at);
  return setting == key + "0" ? "off (" + setting + ")" : setting;
}

}  // namespace rheodem
