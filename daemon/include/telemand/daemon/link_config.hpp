// Configuration of the split-deployment link (config key `link`, docs/link.md). Plain data; the
// YAML reader is parse_link_config(). No DDS types here.
#pragma once

#include <cstdint>
#include <string>

namespace telemand::config {
class MapReader;
}  // namespace telemand::config

namespace telemand::daemon {

using config::MapReader;

/// DDS Security files (config keys link.security.*). All paths absolute after parsing.
struct LinkSecurityConfig {
  bool enabled = false;
  std::string identity_ca;           // identity CA certificate (PEM)
  std::string identity_certificate;  // this side's certificate, signed by the identity CA
  std::string private_key;           // this side's private key (PEM)
  std::string permissions_ca;        // permissions CA certificate (PEM)
  std::string governance;            // governance document signed by the permissions CA (S/MIME)
  std::string permissions;           // this side's permissions signed by the permissions CA
  std::string plugin_dir;            // where libdds_security_{auth,ac,crypto}.so live
};

/// Force-feedback gain against measured link quality (beyond the paper): the gain is
///   g = s(round_trip_ms; delay_full_ms, delay_min_ms) * s(loss; loss_full, loss_min)
/// with s(x; a, b) = 1 for x <= a, gain_min for x >= b and a smoothstep between, then rate
/// limited (full decrease in fall_s, full increase in rise_s). 0 while the link is down.
struct FfGainCurve {
  double delay_full_ms = 80.0;  // round trip up to which the gain stays 1 (paper: 2 x 30 ms worked)
  double delay_min_ms = 300.0;  // round trip at which it reaches gain_min
  double loss_full = 0.10;      // loss ratio up to which the gain stays 1
  double loss_min = 0.50;       // loss ratio at which it reaches gain_min
  double gain_min = 0.0;
  double fall_s = 0.5;  // time for a full 1 -> 0 decrease
  double rise_s = 2.0;  // time for a full 0 -> 1 increase
};

struct LinkConfig {
  std::uint32_t domain_id = 0;
  std::string topic_prefix = "rt/telemand";  // ROS 2: "rt/" + namespace
  std::string cyclonedds_uri;                // Cyclone configuration (XML text or file://...); empty: CYCLONEDDS_URI
  double deadline_ms = 20.0;                 // DDS deadline of the 1 kHz command/feedback topics
  double lease_ms = 200.0;                   // automatic liveliness lease: a dead peer is noticed after this
  double stale_ms = 80.0;                    // samples older than this (one-way, offset corrected) are dropped
  double down_after_ms = 100.0;              // no accepted sample for this long: link down (avatar holds at 100 ms)
  double status_rate_hz = 10.0;              // LinkStatus (clock ping/pong, figures)
  double window_s = 1.0;                     // statistics window (loss ratio, latency percentiles)
  std::uint32_t poll_period_us = 500;        // how often the link thread polls the outgoing shm rings
  /// Wake the poll thread when the next outgoing record is due (arm phase learned from the
  /// records' stamps), poll_period_us being the longest sleep. Not a YAML key: off only for the
  /// benchmark's comparison (BENCH_ALIGN=0).
  bool poll_aligned = true;
  LinkSecurityConfig security;
  /// A split role without security.enabled starts only with this set (then it warns): without
  /// DDS Security anyone who reaches the DDS domain can command the arms.
  bool allow_insecure = false;
  FfGainCurve ff_gain;
};

/// Reads the `link` map (absent keys keep the defaults above); paths relative to base_dir.
/// Throws ConfigError naming file, line, key, expected and found.
LinkConfig parse_link_config(MapReader& link, const std::string& base_dir);

}  // namespace telemand::daemon
