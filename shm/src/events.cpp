// Names of the event codes (shm/events.hpp): the one table both the daemon's log and
// telemandctl print, and the one docs/shm.md "Event codes" is checked against.
#include "telemand/shm/events.hpp"

#include <array>

namespace telemand::shm {
namespace {

constexpr std::array kEventCodes = {
    EventCodeInfo{kEventStateChange, "state_change"},
    EventCodeInfo{kEventBackendFault, "backend_fault"},
    EventCodeInfo{kEventNonFiniteTorque, "nonfinite_torque"},
    EventCodeInfo{kEventSafetyStop, "safety_stop"},
    EventCodeInfo{kEventAvatarStopped, "avatar_stopped"},
    EventCodeInfo{kEventAckAccepted, "ack"},
    EventCodeInfo{kEventDeviceInvalid, "device_invalid"},
    EventCodeInfo{kEventPartnerFault, "partner_fault"},
    EventCodeInfo{kEventDeviceDegraded, "device_degraded"},
    EventCodeInfo{kEventDaemonStart, "daemon_start"},
    EventCodeInfo{kEventDaemonStop, "daemon_stop"},
    EventCodeInfo{kEventRtFallback, "rt_fallback"},
    EventCodeInfo{kEventRequestRejected, "request_rejected"},
    EventCodeInfo{kEventModeChanged, "mode_changed"},
    EventCodeInfo{kEventRequestsDropped, "requests_dropped"},
    EventCodeInfo{kEventMemoryLock, "memory_lock"},
    EventCodeInfo{kEventArmStalled, "arm_stalled"},
    EventCodeInfo{kEventArmResumed, "arm_resumed"},
    EventCodeInfo{kEventFaultAck, "fault_ack"},
    EventCodeInfo{kEventCalibration, "calibration"},
    EventCodeInfo{kEventCalibrationFailed, "calibration_failed"},
    EventCodeInfo{kEventReloadAccepted, "reload_accepted"},
    EventCodeInfo{kEventReloadRejected, "reload_rejected"},
    EventCodeInfo{kEventReloadNeedsRestart, "reload_needs_restart"},
    EventCodeInfo{kEventLinkUp, "link_up"},
    EventCodeInfo{kEventLinkDown, "link_down"},
    EventCodeInfo{kEventLinkPeer, "link_peer"},
    EventCodeInfo{kEventLinkSecurity, "link_security"},
    EventCodeInfo{kEventLinkInvalid, "link_invalid"},
    EventCodeInfo{kEventLinkInsecure, "link_insecure"},
    EventCodeInfo{kEventOverruns, "overruns"},
    EventCodeInfo{kEventDeadlineMiss, "deadline_miss"},
    EventCodeInfo{kEventFlightRecord, "flight_record"},
    EventCodeInfo{kEventFlightRecordFailed, "flight_record_failed"},
};

constexpr bool strictly_increasing() {
  for (std::size_t i = 1; i < kEventCodes.size(); ++i) {
    if (kEventCodes[i].code <= kEventCodes[i - 1].code) return false;
  }
  return true;
}
static_assert(strictly_increasing(), "kEventCodes: one entry per code, in increasing code order");

}  // namespace

std::span<const EventCodeInfo> event_codes() noexcept {
  return kEventCodes;
}

inline namespace events {

const char* event_code_name(std::uint32_t code) noexcept {
  for (const EventCodeInfo& e : kEventCodes) {
    if (e.code == code) return e.name;
  }
  return "unknown";
}

}  // namespace events

}  // namespace telemand::shm
