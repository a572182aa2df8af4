// Counts heap allocations while g_count_allocations is set, for the tests and benchmarks
// that prove a per-tick function allocates nothing. glibc lets a program interpose malloc
// and its relatives (its own __libc_* entry points do the work); Eigen and KDL allocate
// through them. Include this in exactly one source file of an executable: it defines the
// allocation functions of the whole program.
#pragma once

#include <cerrno>
#include <cstddef>

inline bool g_count_allocations = false;
inline long g_allocations = 0;

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* ptr, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);

void* malloc(std::size_t size) {
  if (g_count_allocations) ++g_allocations;
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  if (g_count_allocations) ++g_allocations;
  return __libc_calloc(count, size);
}
void* realloc(void* ptr, std::size_t size) {
  if (g_count_allocations) ++g_allocations;
  return __libc_realloc(ptr, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  if (g_count_allocations) ++g_allocations;
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  if (g_count_allocations) ++g_allocations;
  *out = __libc_memalign(alignment, size);
  return *out ? 0 : ENOMEM;
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  if (g_count_allocations) ++g_allocations;
  return __libc_memalign(alignment, size);
}
}
