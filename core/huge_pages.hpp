#pragma once
// The program's arrays on transparent huge pages (2 MiB instead of 4 KiB).
//
// At large N the particle, record and pair arrays span hundreds of MB (~450 MB at 262144
// particles), and with 4 KiB pages nearly every partner the pair loop reads, and every stream
// the integrator walks, needs a page-table walk: the processor's TLB maps a few MB. glibc
// (2.35 and later) puts its heap and its large blocks on transparent huge pages when the
// program starts with GLIBC_TUNABLES=glibc.malloc.hugetlb=1, a setting it reads only at start.
// So the program re-executes itself once with that setting, before anything else happens
// (before MPI_Init: every rank does it on its own, with its process id and environment kept).
//
// Measured on one rank (docs/performance.md, "Cost against system size"): at 262144 particles
// 0.92-0.94 times the time per particle-step on 4 KiB pages, at 4096 0.99; the trajectory is
// bitwise the same (placement in memory changes no arithmetic). Nothing happens when the kernel gives huge pages only to
// everything or to nothing (/sys/kernel/mm/transparent_hugepage/enabled not "madvise"), when
// GLIBC_TUNABLES already names the key (the user's choice stands), or with RHEODEM_HUGE_PAGES=0.
#include <string>

namespace rheodem {

// Re-executes the program (/proc/self/exe, same argv and environment plus the glibc setting)
// when huge pages are available on request and not yet asked for; returns only when it does
// not re-execute (or the exec fails: the program then runs on 4 KiB pages).
void reexec_with_huge_pages(char** argv);

// Keeps the memory that the program frees for its next allocations instead of giving it back to
// the kernel: blocks up to 32 MiB (glibc's largest mmap threshold) come from the heap, and the
// heap's free top is never trimmed. Each pair-list rebuild frees and allocates its temporaries
// (history stash, permutation, pair arrays); given back, every one of them came back as fresh
// pages that the kernel faulted in and zeroed (2 MiB at a time on huge pages). Shear loop, one
// thread, A/B against the build before:
// 262144 particles -5 %, 32768 -2.5 %, 4096 within the spread; peak memory at 32768 116 -> 127 MB.
void keep_freed_memory();

// What this process runs on, for the run header and the run file's /build: "glibc.malloc.hugetlb=1",
// or "off (<why>)".
std::string huge_pages_state();

}  // namespace rheodem
