// The allocation guard counts every heap allocation of its own thread and nothing else.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdlib>
#include <memory>
#include <new>
#include <thread>
#include <vector>

#include "common/alloc_guard.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

namespace {

using telemand::test::AllocGuard;

// Keeps the optimiser from eliding an allocation/free pair (allowed since C++14).
template <typename T>
void escape(T* p) {
  asm volatile("" : : "g"(p) : "memory");
}

#define SKIP_IF_GUARD_INACTIVE()                                  \
  if (!AllocGuard::kActive) {                                     \
    GTEST_SKIP() << "sanitizer build: the allocation guard counts nothing"; \
  }

struct alignas(64) CacheLine {
  unsigned char bytes[64];
};

TEST(AllocGuard, CountsNewAndDelete) {
  SKIP_IF_GUARD_INACTIVE();
  AllocGuard guard;
  int* p = new int(7);
  escape(p);
  EXPECT_EQ(guard.allocations(), 1u);
  EXPECT_EQ(guard.allocated_bytes(), sizeof(int));
  delete p;
  EXPECT_EQ(guard.deallocations(), 1u);
}

TEST(AllocGuard, CountsEveryOperatorNewVariant) {
  SKIP_IF_GUARD_INACTIVE();
  AllocGuard guard;
  auto* a = new int[3];
  escape(a);
  auto* b = new (std::nothrow) int;
  escape(b);
  auto* c = new (std::nothrow) int[2];
  escape(c);
  auto* d = new CacheLine;  // aligned operator new (alignment 64 > __STDCPP_DEFAULT_NEW_ALIGNMENT__)
  escape(d);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(d) % 64, 0u);
  auto* e = new CacheLine[2];
  escape(e);
  EXPECT_EQ(guard.allocations(), 5u);
  delete[] a;
  delete b;
  delete[] c;
  delete d;
  delete[] e;
  EXPECT_EQ(guard.deallocations(), 5u);
}

TEST(AllocGuard, CountsVectorGrowth) {
  SKIP_IF_GUARD_INACTIVE();
  std::vector<double> v;
  AllocGuard guard;
  v.push_back(1.0);
  EXPECT_EQ(guard.allocations(), 1u);
}

TEST(AllocGuard, CountsMallocFamily) {
  SKIP_IF_GUARD_INACTIVE();
  AllocGuard guard;
  void* p = std::malloc(32);
  escape(p);
  void* q = std::calloc(4, 8);
  escape(q);
  p = std::realloc(p, 4096);
  escape(p);
  void* r = std::aligned_alloc(64, 128);
  escape(r);
  void* s = nullptr;
  ASSERT_EQ(posix_memalign(&s, 64, 64), 0);
  escape(s);
  EXPECT_EQ(guard.allocations(), 5u);
  EXPECT_EQ(guard.allocated_bytes(), 32u + 32u + 4096u + 128u + 64u);
  std::free(p);
  std::free(q);
  std::free(r);
  std::free(s);
  std::free(nullptr);  // not a deallocation
  EXPECT_EQ(guard.deallocations(), 4u);
}

TEST(AllocGuard, CountsAllocationsInsideSharedLibraries) {
  SKIP_IF_GUARD_INACTIVE();
  // std::string's out-of-line growth lives in libstdc++.so and reaches operator new from there.
  std::string s;
  AllocGuard guard;
  s.assign(100, 'x');
  EXPECT_GE(guard.allocations(), 1u);
}

TEST(AllocGuard, FixedSizeEigenDoesNotAllocate) {
  SKIP_IF_GUARD_INACTIVE();
  Eigen::Matrix<double, 6, 7> J = Eigen::Matrix<double, 6, 7>::Random();
  Eigen::Matrix<double, 7, 1> q = Eigen::Matrix<double, 7, 1>::Random();
  AllocGuard guard;
  Eigen::Matrix<double, 6, 1> v = J * q;
  Eigen::Matrix<double, 7, 7> JtJ = J.transpose() * J;
  Eigen::Matrix<double, 7, 1> x = JtJ.ldlt().solve(q);
  Eigen::JacobiSVD<Eigen::Matrix<double, 6, 7>> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix<double, 7, 1> y = svd.solve(v);
  escape(&v);
  escape(&x);
  escape(&y);
  EXPECT_EQ(guard.allocations(), 0u);
}

TEST(AllocGuard, MaxSizeEigenDoesNotAllocate) {
  SKIP_IF_GUARD_INACTIVE();
  using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, 8, 1>;
  AllocGuard guard;
  Vec a(7);
  a.setOnes();
  Vec b = 2.0 * a;
  escape(&b);
  EXPECT_EQ(guard.allocations(), 0u);
}

TEST(AllocGuard, DynamicEigenAllocates) {
  SKIP_IF_GUARD_INACTIVE();
  AllocGuard guard;
  Eigen::MatrixXd m = Eigen::MatrixXd::Identity(7, 7);
  escape(&m);
  EXPECT_GE(guard.allocations(), 1u);
}

TEST(AllocGuard, IgnoresOtherThreads) {
  SKIP_IF_GUARD_INACTIVE();
  AllocGuard guard;
  std::uint64_t other_thread_count = 0;
  std::thread t;
  {
    // Creating the std::thread allocates its state on this thread; count that separately.
    AllocGuard spawn_guard;
    t = std::thread([&other_thread_count] {
      AllocGuard inner;
      std::vector<int> v(1000, 1);
      escape(v.data());
      auto p = std::make_unique<int>(3);
      escape(p.get());
      other_thread_count = inner.allocations();
    });
    t.join();
    const std::uint64_t spawn_allocations = spawn_guard.allocations();
    EXPECT_EQ(other_thread_count, 2u);
    EXPECT_EQ(guard.allocations(), spawn_allocations);
  }
}

TEST(AllocGuard, NestedGuardsCountIndependently) {
  SKIP_IF_GUARD_INACTIVE();
  AllocGuard outer;
  auto a = std::make_unique<int>(1);
  escape(a.get());
  AllocGuard inner;
  auto b = std::make_unique<int>(2);
  escape(b.get());
  EXPECT_EQ(outer.allocations(), 2u);
  EXPECT_EQ(inner.allocations(), 1u);
}

}  // namespace
