#include "telemand/daemon/link_config.hpp"

#include <filesystem>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/yaml_reader.hpp"

namespace telemand::daemon {

namespace {

// Debian's libddsc0debian ships the three DDS Security plugins outside the linker path.
constexpr const char* kDefaultPluginDir = "/usr/lib/x86_64-linux-gnu/libddsc0debian";

std::string existing_file(MapReader& r, const std::string& key, const std::string& base_dir) {
  const std::string given = r.string(key);
  const std::string path = resolve_path(base_dir, given);
  if (const std::string why = regular_file_problem(path); !why.empty()) {
    r.fail(key, "an existing file (tools/dds/make_identities.sh creates them)", "\"" + path + "\" (" + why + ")");
  }
  return path;
}

}  // namespace

LinkConfig parse_link_config(MapReader& r, const std::string& base_dir) {
  LinkConfig c;
  c.domain_id = static_cast<std::uint32_t>(r.integer("domain_id", 0, 0, 230));
  c.topic_prefix = r.string("topic_prefix", c.topic_prefix);
  c.cyclonedds_uri = r.string("cyclonedds_uri", std::string());
  c.deadline_ms = r.number("deadline_ms", c.deadline_ms, 1.0, 10000.0);
  c.lease_ms = r.number("lease_ms", c.lease_ms, 10.0, 60000.0);
  c.stale_ms = r.number("stale_ms", c.stale_ms, 1.0, 10000.0);
  c.down_after_ms = r.number("down_after_ms", c.down_after_ms, 1.0, 60000.0);
  c.status_rate_hz = r.number("status_rate_hz", c.status_rate_hz, 0.5, 1000.0);
  c.window_s = r.number("window_s", c.window_s, 0.1, 60.0);
  c.poll_period_us = static_cast<std::uint32_t>(r.integer("poll_period_us", c.poll_period_us, 50, 100000));
  c.allow_insecure = r.boolean("allow_insecure", false);
  {
    MapReader s = r.map("security");
    c.security.enabled = s.boolean("enabled", false);
    c.security.plugin_dir = resolve_path(base_dir, s.string("plugin_dir", std::string(kDefaultPluginDir)));
    if (c.security.enabled) {
      c.security.identity_ca = existing_file(s, "identity_ca", base_dir);
      c.security.identity_certificate = existing_file(s, "identity_certificate", base_dir);
      c.security.private_key = existing_file(s, "private_key", base_dir);
      c.security.permissions_ca = existing_file(s, "permissions_ca", base_dir);
      c.security.governance = existing_file(s, "governance", base_dir);
      c.security.permissions = existing_file(s, "permissions", base_dir);
    } else {
      for (const char* k :
           {"identity_ca", "identity_certificate", "private_key", "permissions_ca", "governance", "permissions"}) {
        if (s.has(k)) (void)s.string(k);
      }
    }
    s.finish();
  }
  {
    MapReader g = r.map("ff_gain");
    FfGainCurve& f = c.ff_gain;
    const auto delay = g.numbers("delay_ms", 2, std::vector<double>{f.delay_full_ms, f.delay_min_ms}, 0.0, 1e5);
    const auto loss = g.numbers("loss", 2, std::vector<double>{f.loss_full, f.loss_min}, 0.0, 1.0);
    if (delay[1] <= delay[0])
      g.fail("delay_ms", "[full_gain_up_to, min_gain_from] with the second larger",
             "[" + std::to_string(delay[0]) + ", " + std::to_string(delay[1]) + "]");
    if (loss[1] <= loss[0])
      g.fail("loss", "[full_gain_up_to, min_gain_from] with the second larger",
             "[" + std::to_string(loss[0]) + ", " + std::to_string(loss[1]) + "]");
    f.delay_full_ms = delay[0];
    f.delay_min_ms = delay[1];
    f.loss_full = loss[0];
    f.loss_min = loss[1];
    f.gain_min = g.number("gain_min", f.gain_min, 0.0, 1.0);
    f.fall_s = g.number("fall_s", f.fall_s, 0.0, 60.0);
    f.rise_s = g.number("rise_s", f.rise_s, 0.0, 60.0);
    g.finish();
  }
  r.finish();
  return c;
}

}  // namespace telemand::daemon
