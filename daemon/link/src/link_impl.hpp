// Link::Impl, the state of one link and the parts its two threads run (private to telemand_link):
//   link.cpp      the public Link, the receive and poll threads, the DDS log hub, events and
//                 invalid-sample reports
//   entities.cpp  participant (QoS, DDS Security), topics, readers, writers, waitset; the rings
//   drain.cpp     the one drain routine of the received samples (commands, feedback, status)
//   outgoing.cpp  the outgoing rings: phase-aligned polling, forwarding, feedback publication
//   status.cpp    LinkStatus (ping/pong, peer figures), link state, gain, the LinkQuality snapshot
#pragma once

#include <dds/dds.h>

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "telemand/link/link.hpp"
#include "telemand/shm/ring_names.hpp"
#include "telemand/shm/segment.hpp"
#include "telemand_msgs.h"

namespace telemand::daemon {

using CmdMsg = telemand_msgs_msg_dds__TeleopCommand_;
using FbMsg = telemand_msgs_msg_dds__AvatarFeedback_;
using StatusMsg = telemand_msgs_msg_dds__LinkStatus_;

inline constexpr std::array<const char*, 2> kLinkSides = {"left", "right"};
inline constexpr std::size_t kTakeBatch = 16;
// Phase-aligned polling (Link::Impl::next_outgoing_poll): the lag from a record's stamp to its
// publication starts at 30 us (an arm cycle's compute, docs/BENCHMARKS.md) and adapts in steps,
// within [0, 400] us; a record not there when due is looked for again every 50 us; the alignment
// holds while the newest stamp is less than 10 ms old and one cycle is 0.2-10 ms.
inline constexpr std::int64_t kInitialLagNs = 30'000;
inline constexpr std::int64_t kMaxLagNs = 400'000;
inline constexpr std::int64_t kLagUpNs = 10'000, kLagDownNs = 2'000;
inline constexpr std::uint64_t kRetryNs = 50'000;
inline constexpr std::uint64_t kAlignedForNs = 10'000'000;
inline constexpr std::uint64_t kMinCycleNs = 200'000, kMaxCycleNs = 10'000'000;

struct Link::Impl {
  LinkConfig cfg;
  Options opt;
  LogFn log;
  std::uint64_t session = 0;
  bool is_operator = true;

  dds_entity_t participant = 0;
  dds_entity_t waitset = 0;
  dds_entity_t stop_guard = 0;
  std::array<dds_entity_t, 2> cmd_topic{}, fb_topic{};
  dds_entity_t status_topic = 0;
  std::array<dds_entity_t, 2> out_writer{};  // operator: commands; avatar: feedback
  std::array<dds_entity_t, 2> in_reader{};   // operator: feedback; avatar: commands
  std::array<dds_entity_t, 2> in_cond{};
  dds_entity_t status_writer = 0, status_reader = 0, status_cond = 0;

  // shm
  std::array<shm::RingReader<shm::TeleopCommand>, 2> cmd_out_r;
  std::array<shm::RingWriter<shm::TeleopCommand>, 2> cmd_in_w;
  std::array<shm::RingReader<shm::AvatarFeedback>, 2> fb_out_r;
  std::array<shm::RingWriter<shm::AvatarFeedback>, 2> fb_in_w;
  shm::RingWriter<LinkQuality> quality_w;
  shm::RingWriter<shm::Event> event_w;
  bool has_quality_ring = false, has_event_ring = false;

  // state (link thread only, except what `mutex` guards)
  std::array<std::uint64_t, 2> last_out_source_seq{};
  // Phase-aligned polling of the outgoing rings (run_poll): the arm threads publish once per cycle
  // at a steady phase, so the poll thread sleeps until the next record is due instead of finding
  // it up to a whole poll period late. Per side: stamp and period of the records, and the learned
  // lag from a record's stamp (its cycle's start) to the moment it is in the ring.
  std::array<std::uint64_t, 2> out_stamp_ns{}, out_period_ns{};
  std::array<std::int64_t, 2> out_lag_ns{kInitialLagNs, kInitialLagNs};
  std::array<bool, 2> out_missed{};
  std::array<std::uint64_t, 2> tx_seq{};
  std::array<std::uint64_t, 2> ring_seq{};
  std::uint64_t status_seq = 0;
  std::array<RxTracker, 2> rx{RxTracker(0, 0), RxTracker(0, 0)};
  ClockOffsetEstimator clock;
  // Last peer status (for the echo in ours and the peer's figures).
  std::uint64_t peer_status_session = 0, peer_status_send_ns = 0, peer_status_rx_ns = 0;
  bool have_peer_status = false;
  StatusMsg peer_status{};
  // Avatar: newest accepted command per side (echo in the feedback).
  std::array<std::uint64_t, 2> echo_seq{}, echo_send_ns{}, echo_rx_ns{};
  // Operator: command round trips over the window.
  std::vector<double> window_rtt_ms;
  std::array<double, 2> gain{0.0, 0.0};
  std::uint64_t last_gain_ns = 0;
  LinkState state = LinkState::kDown;
  std::uint32_t peer_alive = 0;
  std::uint64_t deadline_missed = 0, liveliness_lost = 0, link_downs = 0, last_down_ns = 0;
  LinkQuality quality{};
  mutable std::mutex mutex;  // quality snapshot
  std::thread thread, rx_thread;
  std::mutex state_mutex;  // everything the two link threads share (all link state above)
  std::atomic<bool> stop_flag{false};
  std::atomic<std::uint64_t> security_log_count{0};
  std::atomic<std::uint64_t> last_security_log_ns{0};

  CmdMsg cmd_msg{};
  FbMsg fb_msg{};
  std::array<CmdMsg, kTakeBatch> cmd_buf{};
  std::array<FbMsg, kTakeBatch> fb_buf{};
  std::array<StatusMsg, kTakeBatch> status_buf{};
  std::array<void*, kTakeBatch> ptrs{};
  std::array<dds_sample_info_t, kTakeBatch> infos{};

  bool side_on(std::size_t s) const { return (opt.side_mask >> s) & 1u; }

  // entities.cpp
  void create_entities(const shm::Segment& segment);
  /// Cyclone's log sink is process-wide: the first link installs it, every link registers to
  /// see its lines (on_dds_log) and leaves when it is deleted.
  void attach_dds_log();
  void detach_dds_log();
  dds_qos_t* participant_qos() const;

  // link.cpp: the threads, events, reports
  void run_receive();
  void run_poll();
  void event(std::uint32_t code, shm::EventSeverity sev, const std::string& text);
  void report_invalid(std::size_t s, const char* type, const std::string& why, std::uint64_t now);
  void flush_invalid(std::size_t s, std::uint64_t now);
  std::array<std::uint64_t, 2> invalid_unreported{}, invalid_log_ns{};
  std::array<std::string, 2> invalid_type, invalid_why;
  static void on_dds_log(void* self, const char* message, std::uint32_t priority);

  // drain.cpp: every sample the readers hold, taken in batches of kTakeBatch
  void drain();
  void discard_pending();
  template <class Msg, class Handle>
  void drain_reader(dds_entity_t reader, std::array<Msg, kTakeBatch>& buf, Handle&& handle);
  /// A command or feedback sample of side s: session, sequence and age (RxTracker), content
  /// (shm/record_checks.hpp), then into the side's ring.
  template <class Msg>
  void receive_sample(std::size_t s, const Msg& m, std::uint64_t now);
  // Per-type parts of receive_sample.
  void on_arrival(std::size_t s, const CmdMsg& m, std::uint64_t now);
  void on_arrival(std::size_t s, const FbMsg& m, std::uint64_t now);
  void apply(std::size_t s, const CmdMsg& m, shm::TeleopCommand& c, std::uint64_t now);
  void apply(std::size_t s, const FbMsg& m, shm::AvatarFeedback& f, std::uint64_t now);

  // outgoing.cpp
  /// Forwards the newest outgoing record of each side; bit s set when side s had a new one.
  std::uint32_t forward_outgoing();
  void note_outgoing(std::size_t side, std::uint64_t seq, std::uint64_t stamp_ns);
  std::uint64_t next_outgoing_poll(std::uint64_t now, std::uint64_t regular_ns) const;
  std::uint64_t outgoing_due(std::size_t side) const;
  void adapt_outgoing_lag(std::uint32_t forwarded, std::uint64_t now, const std::array<std::uint64_t, 2>& due);
  void publish_command(std::size_t side, const shm::TeleopCommand& c);
  void publish_feedback(std::size_t side, const shm::AvatarFeedback& f);

  // status.cpp
  void receive_status(const StatusMsg& m, std::uint64_t now);
  void publish_status();
  void update_state(std::uint64_t now);
  void update_gain(std::uint64_t now);
  void snapshot(std::uint64_t now, bool window_closed);
};

}  // namespace telemand::daemon
