// Counting the heap allocations of a piece of code: glibc lets a program replace malloc &
// co.; these count every call made while counting, in this process and its libraries.
// Include in exactly one file of a test binary (it defines malloc, calloc, realloc, free).
#pragma once

#include <atomic>
#include <cstddef>
#include <functional>

extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void __libc_free(void*);

namespace kiwi_test {
inline std::atomic<bool> g_counting_allocations{false};
inline std::atomic<long> g_allocations{0};

/// Heap allocations made while `work` runs (any thread).
inline long allocationsDuring(const std::function<void()>& work) {
  g_allocations = 0;
  g_counting_allocations = true;
  work();
  g_counting_allocations = false;
  return g_allocations.load();
}
}  // namespace kiwi_test

extern "C" void* malloc(std::size_t size) {
  if (kiwi_test::g_counting_allocations.load(std::memory_order_relaxed)) ++kiwi_test::g_allocations;
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t count, std::size_t size) {
  if (kiwi_test::g_counting_allocations.load(std::memory_order_relaxed)) ++kiwi_test::g_allocations;
  return __libc_calloc(count, size);
}
extern "C" void* realloc(void* ptr, std::size_t size) {
  if (kiwi_test::g_counting_allocations.load(std::memory_order_relaxed)) ++kiwi_test::g_allocations;
  return __libc_realloc(ptr, size);
}
extern "C" void free(void* ptr) { __libc_free(ptr); }
