// What the fused CPU kernels (deform_columns.cpp, winograd.cpp) share: instruction-set clones and
// the error strings handed back to Rust.
#pragma once

#include <cstdlib>
#include <cstring>

// The kernels are written once and compiled into each instruction-set clone (GRASP_CLONES):
// everything they call must be inlined there, or it runs as baseline x86-64 code.
#define GRASP_INLINE __attribute__((always_inline))

// One copy of each kernel per instruction set (AVX-512, AVX2, baseline), picked when the library
// loads: the binary runs on any x86-64, and the channel loops use the widest vectors there are.
// The x86-64 levels (GCC 11+) rather than single features: "avx2" alone leaves out FMA (and an
// "fma" clone loses to "avx2" in the dispatch order), so every multiply-add took two instructions.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 11
#define GRASP_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#elif defined(__x86_64__) && defined(__GNUC__)
#define GRASP_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define GRASP_CLONES
#endif

namespace grasp {

// A malloc'd copy of `what` (an error message, the profiler's summary), for the Rust side to
// free with `grasp_native_free_error` (`take_string` in src/deform/native.rs).
inline char* malloc_copy(const char* what) {
  const size_t len = std::strlen(what);
  char* out = static_cast<char*>(std::malloc(len + 1));
  if (out) std::memcpy(out, what, len + 1);
  return out;
}

}  // namespace grasp

// The body of an extern "C" entry point: null on success, else the exception's message
// (variadic, so that commas in the body survive the preprocessor).
#define GRASP_TRY_RETURN_ERROR(name, ...)                           \
  try {                                                             \
    __VA_ARGS__;                                                    \
    return nullptr;                                                 \
  } catch (const c10::Error& e) {                                   \
    return grasp::malloc_copy(e.what_without_backtrace());           \
  } catch (const std::exception& e) {                               \
    return grasp::malloc_copy(e.what());                             \
  } catch (...) {                                                   \
    return grasp::malloc_copy(name ": unknown C++ exception");       \
  }
