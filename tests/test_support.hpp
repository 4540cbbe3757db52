#pragma once
// Shared by the test files: typed-test scalar list, per-type tolerances, the heap guards
// and the path of the shared reference data. Each tests/test_*.cpp is its own executable
// and includes this header once, so the replacement operator new below is defined once.

#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <string>
#include <type_traits>

#include <Eigen/Core>

namespace quadftc::test {

using Scalars = ::testing::Types<float, double>;

/// Names the typed-test instances "float" and "double" (and gives TYPED_TEST_SUITE its
/// third argument, which keeps clang's -Wpedantic quiet about empty variadic macro args).
struct ScalarNames {
  template <typename T>
  static std::string GetName(int /*index*/) {
    return std::is_same<T, float>::value ? "float" : "double";
  }
};

/// Tolerances per scalar: `tight` for a few operations, `loose` for long chains.
template <typename Scalar>
struct Tol;
template <>
struct Tol<float> {
  static constexpr float tight = 2e-6f;
  static constexpr float loose = 1e-4f;
};
template <>
struct Tol<double> {
  static constexpr double tight = 1e-13;
  static constexpr double loose = 1e-9;
};

/// A tolerance chosen per scalar: `f` for float, `d` for double.
template <typename Scalar>
constexpr Scalar per_type(double f, double d) {
  return static_cast<Scalar>(std::is_same<Scalar, float>::value ? f : d);
}

inline std::atomic<std::size_t>& heap_allocations() {
  static std::atomic<std::size_t> count{0};
  return count;
}

/// RAII: inside its scope every heap allocation is counted (replacement operator new),
/// and Eigen's own allocations trap (EIGEN_RUNTIME_NO_MALLOC). Check allocations() == 0.
class NoHeap {
 public:
  NoHeap() : start_(heap_allocations().load()) {
#ifdef EIGEN_RUNTIME_NO_MALLOC
    Eigen::internal::set_is_malloc_allowed(false);
#endif
  }
  ~NoHeap() {
#ifdef EIGEN_RUNTIME_NO_MALLOC
    Eigen::internal::set_is_malloc_allowed(true);
#endif
  }
  NoHeap(const NoHeap&) = delete;
  NoHeap& operator=(const NoHeap&) = delete;
  [[nodiscard]] std::size_t allocations() const { return heap_allocations().load() - start_; }

 private:
  std::size_t start_;
};

/// Path of a file under ../shared (CMake passes QUADFTC_SHARED_DIR).
inline std::string shared_path(const std::string& relative) {
#ifdef QUADFTC_SHARED_DIR
  return std::string(QUADFTC_SHARED_DIR) + "/" + relative;
#else
  return "../shared/" + relative;
#endif
}

}  // namespace quadftc::test

// Counting replacements of the global allocation functions (one definition per test binary).
// Not inlined: GCC 12 at -O3 would otherwise see malloc inside operator new and free inside
// operator delete in one function and warn about a mismatch that is not one
// (-Wmismatched-new-delete, and -Wstringop-overflow on the sizes it then infers).
[[gnu::noinline]] void* operator new(std::size_t size) {
  ++quadftc::test::heap_allocations();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return ::operator new(size); }
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
