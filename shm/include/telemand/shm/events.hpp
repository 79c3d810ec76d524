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

inline constexpr std::uint32_t kEventStateChange = 1;      // arm state machine transition (from/to set)
inline constexpr std::uint32_t kEventBackendFault = 2;     // backend returned TM_FAULT for the arm or its sensor
inline constexpr std::uint32_t kEventNonFiniteTorque = 3;  // controller produced NaN/inf; previous torque kept
inline constexpr std::uint32_t kEventSafetyStop = 4;       // avatar arm entered its safety stop (text: reason, value)
inline constexpr std::uint32_t kEventAvatarStopped = 5;    // operator arm: its avatar arm stopped / runs again
inline constexpr std::uint32_t kEventAckAccepted = 6;      // telemandctl ack delivered to an avatar arm
inline constexpr std::uint32_t kEventDeviceInvalid = 7;    // a device value failed its boundary check (arm, device, field, value)
inline constexpr std::uint32_t kEventPartnerFault = 8;     // the other arm of this side faulted or stalled / is back
inline constexpr std::uint32_t kEventDeviceDegraded = 9;   // a device reported TM_DEGRADED (count, device)
inline constexpr std::uint32_t kEventDaemonStart = 10;     // daemon running (text: clock, role, config)
inline constexpr std::uint32_t kEventDaemonStop = 11;      // shutdown requested (text: reason)
inline constexpr std::uint32_t kEventRtFallback = 12;      // SCHED_FIFO refused, running SCHED_OTHER
inline constexpr std::uint32_t kEventRequestRejected = 13; // a telemandctl request this version does not handle
inline constexpr std::uint32_t kEventModeChanged = 14;     // telemandctl mode applied (text: mode, sender)
inline constexpr std::uint32_t kEventRequestsDropped = 15; // requests over the rate limit dropped (text: count)
inline constexpr std::uint32_t kEventMemoryLock = 16;      // mlockall refused (text: reason); fatal with require_rt
inline constexpr std::uint32_t kEventArmStalled = 17;      // supervisor: an arm thread made no cycle for stall_timeout (arm set)
inline constexpr std::uint32_t kEventArmResumed = 18;      // supervisor: a stalled arm thread cycles again
inline constexpr std::uint32_t kEventFaultAck = 19;        // a latched fault acknowledged (telemandctl ack / auto recovery)
inline constexpr std::uint32_t kEventCalibration = 20;       // F/T calibration progress / result for the arm (text: step, figures)
inline constexpr std::uint32_t kEventCalibrationFailed = 21; // F/T calibration refused or failed for the arm (text: why)
inline constexpr std::uint32_t kEventReloadAccepted = 30;     // hot reload applied (text: set number, changed keys) or no change
inline constexpr std::uint32_t kEventReloadRejected = 31;     // hot reload refused, last good set kept (text: first error)
inline constexpr std::uint32_t kEventReloadNeedsRestart = 32; // changed keys a reload does not apply (text: the keys)
// Split-deployment link (docs/link.md), published by the link thread (arm: none).
inline constexpr std::uint32_t kEventLinkUp = 40;        // peer alive and samples fresh
inline constexpr std::uint32_t kEventLinkDown = 41;      // liveliness lost or no sample (reason in text)
inline constexpr std::uint32_t kEventLinkPeer = 42;      // new peer session adopted / peer restarted
inline constexpr std::uint32_t kEventLinkSecurity = 43;  // DDS Security refused a participant or endpoint
inline constexpr std::uint32_t kEventLinkInvalid = 44;   // received samples dropped: content invalid (count, reason)
inline constexpr std::uint32_t kEventLinkInsecure = 45;  // split role running without DDS Security (link.allow_insecure)
// Supervision of the arm threads (realtime clock), published by the supervision loop.
inline constexpr std::uint32_t kEventOverruns = 50;      // an arm thread missed deadlines (text: count in the last second)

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
