// ParamMailbox under ThreadSanitizer (target rt_test_param_mailbox_tsan; a plain main(), no
// uninstrumented gtest). TSan (halt_on_error=1) proves the hand-over has no data race; the sets'
// self-checks prove no torn or overwritten set reaches the consumer. Exit code 0 = pass.
#include <cstdio>

#include "rt/param_mailbox_stress.hpp"

int main() {
  const std::uint64_t kPosts = 200000;
  const auto r = telemand::test::run_mailbox_stress(kPosts);
  std::printf("param mailbox stress: %llu posts, %llu taken, %llu torn, %llu backwards, %llu changed while held, last %llu\n",
              static_cast<unsigned long long>(kPosts), static_cast<unsigned long long>(r.taken),
              static_cast<unsigned long long>(r.torn), static_cast<unsigned long long>(r.backwards),
              static_cast<unsigned long long>(r.changed), static_cast<unsigned long long>(r.last));
  const bool ok = r.taken > 0 && r.torn == 0 && r.backwards == 0 && r.changed == 0 && r.last == kPosts;
  std::puts(ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}
