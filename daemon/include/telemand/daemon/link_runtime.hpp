// The daemon's side of the split-deployment link: what the runtime adds in roles operator and
// avatar (docs/link.md "In the daemon"). Kept here so runtime.cpp needs only a few lines:
//   rings.push_back(link_ring_spec());                      // with the other rings
//   link = make_daemon_link(cfg, *segment, log);            // after the segment; nullptr in role both
//   if (link) link->start();  ...  if (link) link->stop();  // around the arm threads' run
//   write_link_report(json, link.get());                    // in the run report
#pragma once

#include <memory>
#include <string>

#include "telemand/daemon/config.hpp"
#include "telemand/link/link.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::daemon {

class Json;

/// The "link" ring of LinkQuality records (single writer: the link thread), 16 deep.
shm::RingSpec link_ring_spec();

/// The link of a split-deployment daemon: role operator bridges the operator arms' sides, role
/// avatar the avatar arms' sides; nullptr in role both. Throws ConfigError for lockstep with a
/// split role (the peer runs on another clock) and LinkError when DDS refuses the set-up.
std::unique_ptr<Link> make_daemon_link(const DaemonConfig& cfg, const shm::Segment& segment,
                                       void (*log)(const char* level, const std::string& message));
/// Refuses what make_daemon_link() refuses before anything is built (--check-config): lockstep
/// with a split role (ConfigError citing the clock key), and a split role without DDS Security
/// unless link.allow_insecure is set (ConfigError naming both keys).
void check_link_config(const DaemonConfig& cfg);
/// The log warning of a split role that runs without DDS Security (allowed by
/// link.allow_insecure); empty in role both or with security.
std::string insecure_link_warning(const DaemonConfig& cfg);
/// The run report's "link" object: {"enabled": false} in role both, else the link's last figures
/// (state, clock offset, round trips, ff_gain, totals, per bridged side the receive figures).
void write_link_report(Json& j, const Link* link);

}  // namespace telemand::daemon
