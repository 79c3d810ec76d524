// The split-deployment link thread (issue 6, docs/link.md): a non-realtime thread that bridges the
// shm rings and Eclipse Cyclone DDS in each direction. The arm threads never touch DDS; they see
// the same rings as in role `both`.
//   operator: cmd.<side> ring -> rt/telemand/<side>/teleop_command;  avatar_feedback -> fb.<side>
//   avatar:   fb.<side> ring  -> rt/telemand/<side>/avatar_feedback; teleop_command  -> cmd.<side>
// Both publish rt/telemand/link_status (clock ping/pong, figures) and write LinkQuality into the
// ring "link" (when the segment has it). Stale, out-of-order, duplicate and other-session samples
// are dropped, never written to a ring.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "telemand/shm/events.hpp"  // kEventLink* codes the link publishes
#include "telemand/daemon/link_config.hpp"
#include "telemand/daemon/link_quality.hpp"

namespace telemand::shm {
class Segment;
}

namespace telemand::daemon {

class LinkError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class LinkRole : std::uint32_t { kOperator = 1, kAvatar = 2 };

class Link {
 public:
  using LogFn = std::function<void(const char* level, const std::string& message)>;
  struct Options {
    LinkRole role = LinkRole::kOperator;
    std::uint32_t side_mask = 3;  // bit 0 left, bit 1 right: the sides whose arms run
    /// Benchmark: the avatar answers every command at once with a feedback (no arm in the loop).
    bool echo = false;
    /// Keep every command -> feedback round trip (ns, from the command's DDS write to the echoing
    /// feedback's arrival, avatar processing included) for take_rtt_samples() (benchmark, tests).
    bool record_rtt = false;
    /// With record_rtt on the operator, against an avatar in echo mode: also keep the round trip
    /// from the command record's shm stamp (TeleopCommand::stamp_ns, CLOCK_MONOTONIC) to the
    /// echo's arrival, i.e. with the operator's ring polling (take_ring_rtt_samples()).
    bool echo_stamp = false;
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
  /// Round trips recorded so far (Options::record_rtt), ns; clears them.
  std::vector<std::uint64_t> take_rtt_samples();
  /// Round trips from the command's shm stamp (Options::echo_stamp), ns; clears them.
  std::vector<std::uint64_t> take_ring_rtt_samples();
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
