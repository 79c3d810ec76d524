// The split-deployment link (docs/link.md): a non-realtime component that bridges the shm rings
// and Eclipse Cyclone DDS in each direction. The arm threads never touch DDS; they see the same
// rings as in role `both`.
//   operator: cmd.<side> ring -> rt/telemand/<side>/teleop_command;  avatar_feedback -> fb.<side>
//   avatar:   fb.<side> ring  -> rt/telemand/<side>/avatar_feedback; teleop_command  -> cmd.<side>
// Both publish rt/telemand/link_status (clock ping/pong, figures) and write LinkQuality into the
// ring "link" (when the segment has it). Stale, out-of-order, duplicate and other-session samples
// are dropped, never written to a ring; so are samples whose content fails the record checks
// (telemand/shm/record_checks.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

#include "telemand/link/link_config.hpp"
#include "telemand/link/link_quality.hpp"
#include "telemand/shm/events.hpp"  // shm::kEventLink* codes the link publishes
#include "telemand/shm/records.hpp"
#include "telemand/shm/role.hpp"

namespace telemand::shm {
class Segment;
}

namespace telemand::daemon {

class LinkError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Sees the samples the link accepts and the records it forwards, on the link's threads (with its
/// state lock held: keep it short). For measurement tools (tests/bench/bench_link.cpp); the daemon
/// sets none.
class LinkTap {
 public:
  virtual ~LinkTap() = default;
  /// Avatar, poll thread: feedback record `f` of side `side`'s ring is due for publication;
  /// false keeps it back (the record still paces the phase-aligned polling).
  virtual bool forward_feedback(std::size_t side, const shm::AvatarFeedback& f) {
    (void)side, (void)f;
    return true;
  }
  /// Avatar: command `c` was accepted at `rx_ns` and written to side `side`'s ring. Returning
  /// true with `reply` filled publishes that feedback at once on the side's feedback topic (it
  /// echoes this command like every feedback does).
  virtual bool on_command(std::size_t side, const shm::TeleopCommand& c, std::uint64_t rx_ns,
                          shm::AvatarFeedback& reply) {
    (void)side, (void)c, (void)rx_ns, (void)reply;
    return false;
  }
  /// Operator: a feedback that echoes a command arrived at `rx_ns` (before its content checks):
  /// `echo_send_ns` is the echoed command's DDS write time (our clock), `source_stamp_ns` the
  /// feedback's source stamp.
  virtual void on_echo(std::size_t side, std::uint64_t echo_send_ns, std::uint64_t source_stamp_ns,
                       std::uint64_t rx_ns) {
    (void)side, (void)echo_send_ns, (void)source_stamp_ns, (void)rx_ns;
  }
};

class Link {
 public:
  using LogFn = std::function<void(const char* level, const std::string& message)>;
  struct Options {
    shm::Role role = shm::Role::kOperator;  // kOperator or kAvatar
    std::uint32_t side_mask = 3;            // bit 0 left, bit 1 right: the sides whose arms run
    LinkTap* tap = nullptr;                 // not owned; outlives the link
  };

  /// Creates the DDS participant (with DDS Security when configured), topics, readers and writers
  /// and opens the rings in `segment` (owner mapping). Throws LinkError with the DDS reason.
  Link(const LinkConfig& config, const Options& options, const shm::Segment& segment, LogFn log);
  ~Link();  // stops the thread, deletes the participant
  Link(const Link&) = delete;
  Link& operator=(const Link&) = delete;

  void start();
  void stop();
  /// Latest figures (as also published into the "link" ring).
  LinkQuality quality() const;
  /// Cyclone DDS log lines the link saw about refused participants/endpoints (security).
  std::uint64_t security_rejections() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Topic names for a prefix ("rt/telemand"): "<prefix>/<side>/teleop_command", ...
std::string link_command_topic(const std::string& prefix, const char* side);
std::string link_feedback_topic(const std::string& prefix, const char* side);
std::string link_status_topic(const std::string& prefix);

}  // namespace telemand::daemon
