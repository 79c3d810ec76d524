#include "telemand/daemon/events.hpp"

namespace telemand::daemon {

const char* event_code_name(std::uint32_t code) noexcept {
  switch (code) {
    case kEventStateChange: return "state_change";
    case kEventBackendFault: return "backend_fault";
    case kEventNonFiniteTorque: return "nonfinite_torque";
    case kEventSafetyStop: return "safety_stop";
    case kEventAvatarStopped: return "avatar_stopped";
    case kEventAckAccepted: return "ack";
    case kEventDeviceInvalid: return "device_invalid";
    case kEventPartnerFault: return "partner_fault";
    case kEventDeviceDegraded: return "device_degraded";
    case kEventModeChanged: return "mode_changed";
    case kEventRequestsDropped: return "requests_dropped";
    case kEventMemoryLock: return "memory_lock";
    case kEventArmStalled: return "arm_stalled";
    case kEventArmResumed: return "arm_resumed";
    case kEventFaultAck: return "fault_ack";
    case kEventReloadAccepted: return "reload_accepted";
    case kEventReloadRejected: return "reload_rejected";
    case kEventReloadNeedsRestart: return "reload_needs_restart";
    case kEventDaemonStart: return "daemon_start";
    case kEventDaemonStop: return "daemon_stop";
    case kEventRtFallback: return "rt_fallback";
    case kEventRequestRejected: return "request_rejected";
    case kEventCalibration: return "calibration";
    case kEventCalibrationFailed: return "calibration_failed";
    case kEventLinkUp: return "link_up";
    case kEventLinkDown: return "link_down";
    case kEventLinkPeer: return "link_peer";
    case kEventLinkSecurity: return "link_security";
    case kEventLinkInvalid: return "link_invalid";
    case kEventLinkInsecure: return "link_insecure";
    case kEventOverruns: return "overruns";
    default: return "unknown";
  }
}

}  // namespace telemand::daemon
