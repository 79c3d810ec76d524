// Segment create/attach/validation against /dev/shm (docs/shm.md "Objects", "Header").
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "shm/ring_test_util.hpp"

namespace telemand::shm {
namespace {

using test::numbered_sample;
using test::unique_instance;

std::vector<RingSpec> small_rings() {
  return {RingSpec::of<ArmSample>("sample.test", 100), RingSpec::of<Event>(kEventsRing, 16, true)};
}

bool object_exists(const std::string& instance, const char* suffix = "") {
  struct stat st{};
  return stat(("/dev/shm/telemand." + instance + suffix).c_str(), &st) == 0;
}

ShmError::Code error_code(const std::function<void()>& f, std::string* what = nullptr) {
  try {
    f();
  } catch (const ShmError& e) {
    if (what != nullptr) *what = e.what();
    return e.code();
  }
  ADD_FAILURE() << "no ShmError thrown";
  return ShmError::Code::kSystem;
}

// A raw object with a hand-written header, as a foreign or older program would leave it.
void write_raw_object(const std::string& instance, const std::function<void(unsigned char*)>& fill,
                      std::size_t size = 4096) {
  const std::string name = "/telemand." + instance;
  const int fd = shm_open(name.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0640);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(ftruncate(fd, static_cast<off_t>(size)), 0);
  void* p = mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  ASSERT_NE(p, MAP_FAILED);
  fill(static_cast<unsigned char*>(p));
  munmap(p, size);
  close(fd);
}

TEST(Segment, ObjectNameAndInstanceValidation) {
  EXPECT_EQ(Segment::object_name("default"), "/telemand.default");
  EXPECT_EQ(Segment::object_name("A-b_9"), "/telemand.A-b_9");
  EXPECT_EQ(RequestChannel::object_name("x"), "/telemand.x.req");
  EXPECT_EQ(Segment::object_name(std::string(48, 'a')), "/telemand." + std::string(48, 'a'));
  const std::vector<std::string> bad_names = {"", "a/b", "a.b", "a b", "\xc3\xbc", "../x", std::string(49, 'a')};
  for (const std::string& bad : bad_names) {
    std::string what;
    EXPECT_EQ(error_code([&] { Segment::object_name(bad); }, &what), ShmError::Code::kInvalidArgument) << bad;
    EXPECT_NE(what.find("A-Z a-z 0-9 _ -"), std::string::npos) << what;
    EXPECT_EQ(error_code([&] { Segment::create(bad, small_rings()); }), ShmError::Code::kInvalidArgument);
  }
}

TEST(Segment, CreateWritesTheDocumentedHeader) {
  const std::string inst = unique_instance("hdr");
  timespec before{};
  clock_gettime(CLOCK_REALTIME, &before);
  {
    Segment seg = Segment::create(inst, small_rings());
    EXPECT_TRUE(seg.is_owner());
    EXPECT_EQ(seg.replaced_stale_pid(), 0);
    EXPECT_TRUE(seg.notice().empty());
    const SegmentHeader& h = seg.header();
    EXPECT_EQ(std::memcmp(h.magic, "TELEMAND", 8), 0);
    EXPECT_EQ(h.layout_version, kLayoutVersion);
    EXPECT_EQ(h.header_size, 192u);
    EXPECT_EQ(h.layout_fingerprint, layout_fingerprint());
    EXPECT_EQ(h.owner_pid, getpid());
    EXPECT_EQ(h.ring_count, 2u);
    EXPECT_EQ(h.directory_offset, 192u);
    EXPECT_EQ(std::string(h.instance), inst);
    EXPECT_GE(h.start_realtime_ns, static_cast<std::uint64_t>(before.tv_sec) * 1'000'000'000ULL);
    EXPECT_EQ(h.state.load(), 0u);  // starting
    // Hand layout (ArmSample 1520 B, stride 8 + 1520 = 1528 -> 24 cache lines = 1536):
    // directory 192 + 2*64 = 320; ring 0 at 320: 128 + 128 slots * 1536 = 196736 -> ends at
    // 197056; ring 1 at 197056: 128 + 16 * 192 = 3200 -> 200256; page-rounded 200704.
    const auto dir = seg.directory();
    ASSERT_EQ(dir.size(), 2u);
    EXPECT_STREQ(dir[0].name, "sample.test");
    EXPECT_EQ(dir[0].offset, 320u);
    EXPECT_EQ(dir[0].capacity, 128u);  // 100 rounded up to a power of two
    EXPECT_EQ(dir[0].record_size, 1520u);
    EXPECT_EQ(dir[0].slot_stride, 1536u);
    EXPECT_EQ(dir[0].flags, 0u);
    EXPECT_EQ(dir[0].type_fingerprint, record_fingerprint<ArmSample>());
    EXPECT_STREQ(dir[1].name, kEventsRing);
    EXPECT_EQ(dir[1].offset, 197056u);
    EXPECT_EQ(dir[1].capacity, 16u);
    EXPECT_EQ(dir[1].flags, kRingMultiWriter);
    EXPECT_EQ(h.total_size, 200704u);
    EXPECT_EQ(seg.size_bytes(), 200704u);

    struct stat st{};
    ASSERT_EQ(stat(("/dev/shm/telemand." + inst).c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 07777, 0640u);
    EXPECT_EQ(static_cast<std::uint64_t>(st.st_size), 200704u);
    seg.set_state(SegmentState::kRunning);
    seg.heartbeat(12345);

    Segment view = Segment::attach(inst);
    EXPECT_FALSE(view.is_owner());
    EXPECT_FALSE(view.writable());
    EXPECT_TRUE(view.owner_alive());
    EXPECT_EQ(view.header().state.load(), 1u);
    EXPECT_EQ(view.header().heartbeat_ns.load(), 12345u);
    EXPECT_EQ(view.directory().size(), 2u);
  }
  EXPECT_FALSE(object_exists(inst));  // the owner unlinks on destruction
}

TEST(Segment, ModeIsEnforcedDespiteUmask) {
  const std::string inst = unique_instance("mode");
  const mode_t old = umask(0077);
  {
    Segment seg = Segment::create(inst, small_rings());
    struct stat st{};
    ASSERT_EQ(stat(("/dev/shm/telemand." + inst).c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 07777, 0640u);
  }
  umask(old);
}

TEST(Segment, PublishedRecordsAreVisibleThroughAnAttachedView) {
  const std::string inst = unique_instance("pub");
  Segment seg = Segment::create(inst, small_rings());
  RingWriter<ArmSample> w(seg.ring("sample.test", record_fingerprint<ArmSample>()));
  Segment view = Segment::attach(inst);
  RingReader<ArmSample> r(view.ring("sample.test"), true);
  for (std::uint64_t i = 0; i < 10; ++i) w.publish(numbered_sample(i));
  ArmSample s{};
  for (std::uint64_t i = 0; i < 10; ++i) {
    ASSERT_EQ(r.try_read(s), RingReader<ArmSample>::Result::kOk);
    EXPECT_EQ(s.cycle, i);
    EXPECT_TRUE(test::sample_intact(s));
  }
}

TEST(Segment, SecondCreateIsBusyAndNamesTheOwner) {
  const std::string inst = unique_instance("busy");
  Segment seg = Segment::create(inst, small_rings());
  std::string what;
  EXPECT_EQ(error_code([&] { Segment::create(inst, small_rings()); }, &what), ShmError::Code::kBusy);
  EXPECT_EQ(what, "instance '" + inst + "' is already running (pid " + std::to_string(getpid()) +
                      "); use --instance to start another");
  // The failed attempt left the running segment alone.
  EXPECT_TRUE(object_exists(inst));
  EXPECT_EQ(Segment::attach(inst).header().owner_pid, getpid());
}

TEST(Segment, BusyAcrossProcesses) {
  const std::string inst = unique_instance("busy2");
  Segment seg = Segment::create(inst, small_rings());
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    int rc = 1;
    try {
      Segment::create(inst, small_rings());
    } catch (const ShmError& e) {
      rc = e.code() == ShmError::Code::kBusy ? 0 : 2;
    }
    _exit(rc);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

// A killed daemon is a zombie until its parent reaps it, and kill(pid, 0) succeeds on a zombie:
// owner_alive() reads the process state, so a zombie owner is not alive (docs/shm.md "Liveness").
TEST(Segment, ZombieOwnerIsNotAlive) {
  const std::string inst = unique_instance("zombie");
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto* leaked = new Segment(Segment::create(inst, small_rings()));
    leaked->set_state(SegmentState::kRunning);
    _exit(0);
  }
  siginfo_t info{};
  // WNOWAIT: wait until the child has exited but leave it unreaped (a zombie).
  ASSERT_EQ(waitid(P_PID, static_cast<id_t>(child), &info, WEXITED | WNOWAIT), 0);
  EXPECT_EQ(kill(child, 0), 0) << "a zombie still takes signals";
  {
    Segment view = Segment::attach(inst);
    EXPECT_EQ(view.header().owner_pid, child);
    EXPECT_EQ(view.header().state.load(), static_cast<std::uint32_t>(SegmentState::kRunning));
    EXPECT_FALSE(view.owner_alive());
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_FALSE(Segment::attach(inst).owner_alive());
  shm_unlink(Segment::object_name(inst).c_str());
}

TEST(Segment, StaleSegmentOfADeadOwnerIsReplaced) {
  const std::string inst = unique_instance("stale");
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // Create, then die without running any destructor: the object stays, the lock goes.
    auto* leaked = new Segment(Segment::create(inst, small_rings()));
    (void)leaked;
    _exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(object_exists(inst));
  EXPECT_EQ(Segment::attach(inst).header().owner_pid, child);
  EXPECT_FALSE(Segment::attach(inst).owner_alive());

  Segment seg = Segment::create(inst, small_rings());
  EXPECT_EQ(seg.replaced_stale_pid(), child);
  EXPECT_EQ(seg.notice(), "replaced stale segment /dev/shm/telemand." + inst + " of dead pid " + std::to_string(child));
  EXPECT_EQ(seg.header().owner_pid, getpid());
}

TEST(Segment, StaleObjectWithAFakeHeaderIsReplaced) {
  const std::string inst = unique_instance("fake");
  write_raw_object(inst, [](unsigned char* p) {
    std::memcpy(p, "TELEMAND", 8);
    const std::int32_t dead_pid = 999999;  // any pid: the free lock, not the pid, marks it stale
    std::memcpy(p + 32, &dead_pid, 4);
  });
  Segment seg = Segment::create(inst, small_rings());
  EXPECT_EQ(seg.replaced_stale_pid(), 999999);

  const std::string inst2 = unique_instance("empty");
  write_raw_object(inst2, [](unsigned char*) {}, 16);  // too small for a header
  Segment seg2 = Segment::create(inst2, small_rings());
  EXPECT_EQ(seg2.replaced_stale_pid(), -1);
  EXPECT_NE(seg2.notice().find("no readable header"), std::string::npos);
}

// Objects another user left in /dev/shm (docs/shm.md "Ownership"). Giving an object to another
// user needs root; these tests skip otherwise.
constexpr uid_t kOtherUid = 65534;  // nobody
constexpr uid_t kThirdUid = 64999;  // neither root nor nobody, no passwd entry needed

bool give_to_other_user(const std::string& instance) {
  return chown(("/dev/shm/telemand." + instance).c_str(), kOtherUid, kOtherUid) == 0;
}

uid_t object_uid(const std::string& instance) {
  struct stat st{};
  return stat(("/dev/shm/telemand." + instance).c_str(), &st) == 0 ? st.st_uid : static_cast<uid_t>(-1);
}

TEST(Segment, ForgedHeaderOfAnotherUsersLockedObjectIsNotBelieved) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to give an object to another user";
  const std::string inst = unique_instance("squat");
  // A squatter's object: a valid-looking header naming pid 1 (alive: init), and a lock held on it.
  write_raw_object(inst, [](unsigned char* p) {
    std::memcpy(p, "TELEMAND", 8);
    const std::int32_t init_pid = 1;
    std::memcpy(p + 32, &init_pid, 4);
  });
  ASSERT_TRUE(give_to_other_user(inst));
  const int squat_fd = shm_open(("/telemand." + inst).c_str(), O_RDONLY, 0);
  ASSERT_GE(squat_fd, 0);
  ASSERT_EQ(flock(squat_fd, LOCK_EX | LOCK_NB), 0);

  std::string what;
  EXPECT_EQ(error_code([&] { Segment::create(inst, small_rings()); }, &what), ShmError::Code::kBusy);
  EXPECT_EQ(what.find("already running"), std::string::npos) << what;
  EXPECT_EQ(what.find("pid 1"), std::string::npos) << what;
  EXPECT_NE(what.find("/dev/shm/telemand." + inst + " belongs to user "), std::string::npos) << what;
  EXPECT_NE(what.find("uid 65534)"), std::string::npos) << what;
  EXPECT_NE(what.find("not to this daemon's user root (uid 0)"), std::string::npos) << what;
  EXPECT_NE(what.find("--instance"), std::string::npos) << what;
  EXPECT_EQ(object_uid(inst), kOtherUid);  // left alone
  close(squat_fd);
  shm_unlink(("/telemand." + inst).c_str());
}

TEST(Segment, AnotherUsersUnlockedObjectIsNeitherReplacedNorUsed) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to give an object to another user";
  const std::string inst = unique_instance("foreign");
  write_raw_object(inst, [](unsigned char* p) { std::memcpy(p, "TELEMAND", 8); });
  ASSERT_TRUE(give_to_other_user(inst));
  std::string what;
  EXPECT_EQ(error_code([&] { Segment::create(inst, small_rings()); }, &what), ShmError::Code::kBusy);
  EXPECT_NE(what.find("uid 65534)"), std::string::npos) << what;
  EXPECT_EQ(object_uid(inst), kOtherUid);  // not replaced by a fresh root-owned segment
  EXPECT_TRUE(object_exists(inst));

  // A daemon of a third user cannot even open the 0600 object: the refusal still names its owner.
  const std::string name = "/telemand." + inst;
  ASSERT_EQ(chmod(("/dev/shm" + name).c_str(), 0600), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (setgid(kThirdUid) != 0 || setuid(kThirdUid) != 0) _exit(3);
    try {
      Segment::create(inst, small_rings());
    } catch (const ShmError& e) {
      const std::string m = e.what();
      _exit(e.code() == ShmError::Code::kBusy && m.find("uid 65534)") != std::string::npos &&
                    m.find("not to this daemon's user uid 64999") != std::string::npos
                ? 0
                : 2);
    }
    _exit(1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "0: refused naming the owner, 1: created, 2: other error, 3: setuid failed";
  shm_unlink(name.c_str());
}

// Another user (nobody) creates and removes the name as fast as it can, with mode 0666 so that
// anyone may open it; the daemon runs as a third user, so it can neither remove nobody's objects
// (sticky /dev/shm) nor win every race: retrying ends in "could not create ... after 200
// attempts". Each attempt must end in its own segment or in a refusal naming the churner.
TEST(Segment, AnotherUsersChurnEndsInARefusalNamingItOrInOurOwnSegment) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to run processes as other users";
  const std::string inst = unique_instance("churn");
  const std::string name = "/telemand." + inst;
  const pid_t churner = fork();
  ASSERT_GE(churner, 0);
  if (churner == 0) {
    if (setgid(kOtherUid) != 0 || setuid(kOtherUid) != 0) _exit(3);
    for (;;) {  // until killed
      const int fd = shm_open(name.c_str(), O_RDWR | O_CREAT | O_EXCL, 0666);
      if (fd >= 0) {
        fchmod(fd, 0666);
        close(fd);
        shm_unlink(name.c_str());
      }
    }
  }
  // Until the churner has created the object once.
  for (int i = 0; i < 2000 && object_uid(inst) != kOtherUid; ++i) usleep(1000);
  const pid_t daemon = fork();
  ASSERT_GE(daemon, 0);
  if (daemon == 0) {
    if (setgid(kThirdUid) != 0 || setuid(kThirdUid) != 0) _exit(3);
    int refused = 0, created = 0;
    for (int attempt = 0; attempt < 20; ++attempt) {
      try {
        Segment seg = Segment::create(inst, small_rings());
        ++created;
      } catch (const ShmError& e) {
        const std::string m = e.what();
        if (e.code() != ShmError::Code::kBusy || m.find("belongs to user nobody (uid 65534)") == std::string::npos) {
          std::fprintf(stderr, "attempt %d: %s\n", attempt, m.c_str());
          _exit(2);
        }
        ++refused;
      }
    }
    std::printf("churn: %d refusals naming the churner, %d own segments\n", refused, created);
    std::fflush(stdout);
    _exit(refused + created == 20 ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(daemon, &status, 0), daemon);
  kill(churner, SIGKILL);
  int churner_status = 0;
  waitpid(churner, &churner_status, 0);
  shm_unlink(name.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "2: an attempt failed otherwise (message above), 3: setuid failed";
}

TEST(Segment, AttachToMissingInstanceSaysNoDaemon) {
  const std::string inst = unique_instance("missing");
  std::string what;
  EXPECT_EQ(error_code([&] { Segment::attach(inst); }, &what), ShmError::Code::kNoDaemon);
  EXPECT_EQ(what, "no telemand instance '" + inst + "' is running (no /dev/shm/telemand." + inst + ")");
  EXPECT_EQ(error_code([&] { RequestChannel::attach(inst); }), ShmError::Code::kNoDaemon);
}

TEST(Segment, VersionMismatchIsAClearError) {
  const std::string inst = unique_instance("ver");
  Segment seg = Segment::create(inst, small_rings());
  {
    Segment rw = Segment::attach(inst, /*writable=*/true);
    rw.header().layout_version = 9;
  }
  std::string what;
  EXPECT_EQ(error_code([&] { Segment::attach(inst); }, &what), ShmError::Code::kVersionMismatch);
  EXPECT_NE(what.find("segment layout version 9, this tool understands 6"), std::string::npos) << what;
}

TEST(Segment, FingerprintMismatchIsAClearError) {
  const std::string inst = unique_instance("fp");
  Segment seg = Segment::create(inst, small_rings());
  seg.header().layout_fingerprint ^= 1;
  std::string what;
  EXPECT_EQ(error_code([&] { Segment::attach(inst); }, &what), ShmError::Code::kFingerprintMismatch);
  EXPECT_NE(what.find("rebuild both"), std::string::npos) << what;
}

TEST(Segment, BadMagicIsRejected) {
  const std::string inst = unique_instance("magic");
  write_raw_object(inst, [](unsigned char* p) { std::memcpy(p, "NOTMAGIC", 8); });
  std::string what;
  EXPECT_EQ(error_code([&] { Segment::attach(inst); }, &what), ShmError::Code::kBadMagic);
  EXPECT_NE(what.find("not a telemand segment"), std::string::npos) << what;
  shm_unlink(("/telemand." + inst).c_str());
}

TEST(Segment, RingLookupErrors) {
  const std::string inst = unique_instance("ring");
  Segment seg = Segment::create(inst, small_rings());
  std::string what;
  EXPECT_EQ(error_code([&] { seg.ring("nope"); }, &what), ShmError::Code::kNoSuchRing);
  EXPECT_NE(what.find("rings: sample.test, events"), std::string::npos) << what;
  EXPECT_EQ(error_code([&] { seg.ring(kEventsRing, record_fingerprint<ArmSample>()); }),
            ShmError::Code::kFingerprintMismatch);
  EXPECT_EQ(error_code([&] { RingWriter<ArmSample>{seg.ring(kEventsRing)}; }), ShmError::Code::kFingerprintMismatch);
}

TEST(Segment, InvalidRingSpecsAreRejected) {
  const std::string inst = unique_instance("spec");
  const auto create = [&](std::vector<RingSpec> rings) { return [&inst, rings] { Segment::create(inst, rings); }; };
  EXPECT_EQ(error_code(create({RingSpec::of<Event>("a", 8), RingSpec::of<Event>("a", 8)})),
            ShmError::Code::kInvalidArgument);
  EXPECT_EQ(error_code(create({RingSpec::of<Event>(std::string(32, 'x'), 8)})), ShmError::Code::kInvalidArgument);
  EXPECT_EQ(error_code(create({RingSpec::of<Event>("a", 0)})), ShmError::Code::kInvalidArgument);
  EXPECT_EQ(error_code(create({RingSpec{"odd", 12, 8, 0, false}})), ShmError::Code::kInvalidArgument);
  EXPECT_FALSE(object_exists(inst));
}

TEST(SegmentDeathTest, ReadOnlyAttachCannotWrite) {
  const std::string inst = unique_instance("ro");
  Segment seg = Segment::create(inst, small_rings());
  EXPECT_DEATH(
      {
        Segment view = Segment::attach(inst);
        view.header().owner_pid = 1;  // PROT_READ mapping: SIGSEGV
      },
      "");
  EXPECT_EQ(seg.header().owner_pid, getpid());
}

TEST(DaemonRings, ExactlyTheDocumentedSet) {
  struct Want {
    const char* name;
    std::uint64_t fingerprint;
    std::uint32_t capacity;
    bool multi_writer;
  };
  const std::vector<Want> want = {
      {"cmd.left", record_fingerprint<TeleopCommand>(), 256, false},
      {"cmd.right", record_fingerprint<TeleopCommand>(), 256, false},
      {"fb.left", record_fingerprint<AvatarFeedback>(), 256, false},
      {"fb.right", record_fingerprint<AvatarFeedback>(), 256, false},
      {"sample.operator_left", record_fingerprint<ArmSample>(), 4096, false},
      {"sample.operator_right", record_fingerprint<ArmSample>(), 4096, false},
      {"sample.avatar_left", record_fingerprint<ArmSample>(), 4096, false},
      {"sample.avatar_right", record_fingerprint<ArmSample>(), 4096, false},
      {"sim.operator_left", record_fingerprint<SimProbe>(), 1024, false},
      {"sim.operator_right", record_fingerprint<SimProbe>(), 1024, false},
      {"sim.avatar_left", record_fingerprint<SimProbe>(), 1024, false},
      {"sim.avatar_right", record_fingerprint<SimProbe>(), 1024, false},
      {"events", record_fingerprint<Event>(), 1024, true},
      {"replies", record_fingerprint<Event>(), 1024, true},
  };
  const auto with_sim = daemon_ring_specs(true);
  ASSERT_EQ(with_sim.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(with_sim[i].name, want[i].name);
    EXPECT_EQ(with_sim[i].type_fingerprint, want[i].fingerprint) << want[i].name;
    EXPECT_EQ(with_sim[i].capacity, want[i].capacity) << want[i].name;
    EXPECT_EQ(with_sim[i].multi_writer, want[i].multi_writer) << want[i].name;
  }
  const auto without = daemon_ring_specs(false);
  ASSERT_EQ(without.size(), want.size() - 4);
  for (const RingSpec& s : without) EXPECT_NE(s.name.rfind("sim.", 0), 0u) << s.name;
  // The full set fits a segment (about 20 MB).
  const std::string inst = unique_instance("daemon");
  Segment seg = Segment::create(inst, with_sim);
  EXPECT_EQ(seg.directory().size(), want.size());
  EXPECT_NO_THROW(RingReader<Event>(seg.ring(kEventsRing)));
  EXPECT_NO_THROW(RingReader<Event>(seg.ring(kRepliesRing)));
}

TEST(RequestChannel, SendAndPopInOrder) {
  const std::string inst = unique_instance("req");
  RequestChannel daemon = RequestChannel::create(inst);
  struct stat st{};
  ASSERT_EQ(stat(("/dev/shm/telemand." + inst + ".req").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0660u);

  RequestChannel ctl = RequestChannel::attach(inst);
  Request out{};
  EXPECT_FALSE(daemon.try_pop(out));
  for (std::uint32_t k = 0; k < 5; ++k) {
    Request r{};
    r.id = (std::uint64_t{42} << 32) | k;
    r.type = static_cast<std::uint32_t>(RequestType::kMode);
    r.sender_pid = 42;
    std::snprintf(r.arg, sizeof r.arg, "mode-%u", k);
    EXPECT_TRUE(ctl.send(r));
  }
  for (std::uint32_t k = 0; k < 5; ++k) {
    ASSERT_TRUE(daemon.try_pop(out));
    EXPECT_EQ(out.id & 0xffffffffu, k);
    EXPECT_EQ(std::string(out.arg), "mode-" + std::to_string(k));
  }
  EXPECT_FALSE(daemon.try_pop(out));
  EXPECT_EQ(daemon.lost(), 0u);

  daemon.segment().set_state(SegmentState::kStopped);
  EXPECT_FALSE(ctl.send(Request{}));
}

TEST(RequestChannel, StalledSenderIsSkippedAfterTheTimeout) {
  const std::string inst = unique_instance("reqst");
  RequestChannel daemon = RequestChannel::create(inst);
  RequestChannel ctl = RequestChannel::attach(inst);
  // A sender that took ticket 0 and died before completing it.
  RawRing ring = daemon.segment().ring(kRequestsRing);
  ring.header()->write_index.fetch_add(1);
  Request r{};
  r.id = 7;
  ASSERT_TRUE(ctl.send(r));  // ticket 1
  Request out{};
  EXPECT_FALSE(daemon.try_pop(out, 50'000'000));  // waits for ticket 0 first
  const timespec pause{0, 60'000'000};
  nanosleep(&pause, nullptr);
  ASSERT_TRUE(daemon.try_pop(out, 50'000'000));
  EXPECT_EQ(out.id, 7u);
  EXPECT_EQ(daemon.lost(), 1u);
}

TEST(RequestChannel, SecondDaemonIsBusy) {
  const std::string inst = unique_instance("reqbusy");
  RequestChannel daemon = RequestChannel::create(inst);
  EXPECT_EQ(error_code([&] { RequestChannel::create(inst); }), ShmError::Code::kBusy);
}

}  // namespace
}  // namespace telemand::shm
