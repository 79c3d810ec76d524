// Codes of the Event records in the "events" and "replies" rings (Event::code) and their names.
// docs/shm.md "Event codes" lists every code; tests/shm/test_event_doc.cpp compares that table
// with event_codes() in both directions.
#pragma once

#include <cstdint>
#include <span>

namespace telemand::shm {

/// The codes and event_code_name() live in an inline namespace of their own: code that publishes
/// many of them can name them unqualified with `using namespace shm::events;`, which brings in
/// nothing else of shm.
inline namespace events {

/// Arm state machine transition (from/to set).
inline constexpr std::uint32_t kEventStateChange = 1;
/// Backend returned TM_FAULT for the arm or its sensor.
inline constexpr std::uint32_t kEventBackendFault = 2;
/// Controller produced NaN/inf; previous torque kept.
inline constexpr std::uint32_t kEventNonFiniteTorque = 3;
/// Avatar arm entered its safety stop (text: reason, value).
inline constexpr std::uint32_t kEventSafetyStop = 4;
/// Operator arm: its avatar arm stopped / runs again.
inline constexpr std::uint32_t kEventAvatarStopped = 5;
/// Reply to a telemandctl ack: the arms that took it (text).
inline constexpr std::uint32_t kEventAckAccepted = 6;
/// A device value failed its boundary check (arm, device, field, value).
inline constexpr std::uint32_t kEventDeviceInvalid = 7;
/// The other arm of this side faulted or stalled / is back.
inline constexpr std::uint32_t kEventPartnerFault = 8;
/// A device reported TM_DEGRADED (count, device).
inline constexpr std::uint32_t kEventDeviceDegraded = 9;
/// Daemon running (text: clock, role, config).
inline constexpr std::uint32_t kEventDaemonStart = 10;
/// Shutdown requested (text: reason).
inline constexpr std::uint32_t kEventDaemonStop = 11;
/// SCHED_FIFO refused, running SCHED_OTHER.
inline constexpr std::uint32_t kEventRtFallback = 12;
/// Reply: a telemandctl request refused, or of a type this version does not handle (text: why).
inline constexpr std::uint32_t kEventRequestRejected = 13;
/// Reply to a telemandctl mode request that was applied (text: mode, sender).
inline constexpr std::uint32_t kEventModeChanged = 14;
/// Reply: requests dropped by the rate limit or a full request ring (text: counts).
inline constexpr std::uint32_t kEventRequestsDropped = 15;
/// Mlockall refused (text: reason); fatal with require_rt.
inline constexpr std::uint32_t kEventMemoryLock = 16;
/// Supervisor: an arm thread made no cycle for stall_timeout (arm set).
inline constexpr std::uint32_t kEventArmStalled = 17;
/// Supervisor: a stalled arm thread cycles again.
inline constexpr std::uint32_t kEventArmResumed = 18;
/// A latched fault acknowledged (telemandctl ack / auto recovery).
inline constexpr std::uint32_t kEventFaultAck = 19;
/// F/T calibration progress / result for the arm (text: step, figures).
inline constexpr std::uint32_t kEventCalibration = 20;
/// F/T calibration refused or failed for the arm (text: why).
inline constexpr std::uint32_t kEventCalibrationFailed = 21;
/// Hot reload applied (text: set number, changed keys) or no change.
inline constexpr std::uint32_t kEventReloadAccepted = 30;
/// Hot reload refused, last good set kept (text: first error).
inline constexpr std::uint32_t kEventReloadRejected = 31;
/// Changed keys a reload does not apply (text: the keys).
inline constexpr std::uint32_t kEventReloadNeedsRestart = 32;

// Split-deployment link (docs/link.md), published by the link thread (arm: none).
/// Peer alive and samples fresh.
inline constexpr std::uint32_t kEventLinkUp = 40;
/// Liveliness lost or no sample (reason in text).
inline constexpr std::uint32_t kEventLinkDown = 41;
/// New peer session adopted / peer restarted.
inline constexpr std::uint32_t kEventLinkPeer = 42;
/// DDS Security refused a participant or endpoint.
inline constexpr std::uint32_t kEventLinkSecurity = 43;
/// Received samples dropped: content invalid (count, reason).
inline constexpr std::uint32_t kEventLinkInvalid = 44;
/// Split role running without DDS Security (link.allow_insecure).
inline constexpr std::uint32_t kEventLinkInsecure = 45;

// Supervision of the arm threads (realtime clock), published by the supervision loop.
/// An arm thread missed deadlines (text: count in the last second).
inline constexpr std::uint32_t kEventOverruns = 50;
/// An arm cycle ended its write past its deadline (realtime clock), published by the arm thread
/// (text: how late, the stage with the largest share and its time; rate-limited to 1/s with the
/// count since the last report; docs/ARCHITECTURE.md "The cycle's stages").
inline constexpr std::uint32_t kEventDeadlineMiss = 51;

// The flight recorder (docs/recording.md "Flight recorder"), published by its writer thread.
/// A flight record was written (text: the file name in flight_recorder.directory, then the
/// trigger(s) in parentheses: "flight-<instance>-<UTC>-stop.mcap (stop)").
inline constexpr std::uint32_t kEventFlightRecord = 60;
/// A flight record could not be written (text: the trigger(s) or file name and the reason).
inline constexpr std::uint32_t kEventFlightRecordFailed = 61;

/// Name of an event code ("state_change", ...); "unknown" for a code not in event_codes().
const char* event_code_name(std::uint32_t code) noexcept;

}  // namespace events

/// One event code and its name.
struct EventCodeInfo {
  std::uint32_t code;
  const char* name;
};

/// Every event code, in increasing code order.
std::span<const EventCodeInfo> event_codes() noexcept;

}  // namespace telemand::shm
