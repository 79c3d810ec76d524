// link_rogue: a DDS participant that tries to drive an avatar arm by publishing TeleopCommand
// samples on a telemand topic, for the security tests. Without --security-dir it is an
// unauthenticated participant; with it, it uses the given identity and permissions (e.g. the
// avatar's, which may not publish commands, or one from another CA).
//   link_rogue --domain D --topic T [--uri XML] [--duration S] [--security-dir DIR --identity NAME
//              [--permissions NAME]] [--plugin-dir DIR]
// Exit: 0 published, 3 the writer (or participant) was refused locally, 2 usage error.
#include <dds/dds.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include "telemand_msgs.h"

int main(int argc, char** argv) {
  std::uint32_t domain = 0;
  std::string topic, uri, sec_dir, identity, permissions, plugin_dir = "/usr/lib/x86_64-linux-gnu/libddsc0debian";
  double duration_s = 2.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--domain")
      domain = static_cast<std::uint32_t>(std::atoi(v.c_str()));
    else if (a == "--topic")
      topic = v;
    else if (a == "--uri")
      uri = v;
    else if (a == "--duration")
      duration_s = std::atof(v.c_str());
    else if (a == "--security-dir")
      sec_dir = v;
    else if (a == "--identity")
      identity = v;
    else if (a == "--permissions")
      permissions = v;
    else if (a == "--plugin-dir")
      plugin_dir = v;
    else {
      std::fprintf(stderr, "link_rogue: unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  if (topic.empty()) return 2;
  if (permissions.empty()) permissions = identity;
  if (!uri.empty()) dds_create_domain(domain, uri.c_str());
  dds_qos_t* pq = dds_create_qos();
  if (!sec_dir.empty()) {
    auto f = [&](const std::string& n) { return "file:" + sec_dir + "/" + n; };
    dds_qset_prop(pq, "dds.sec.auth.library.path", (plugin_dir + "/libdds_security_auth.so").c_str());
    dds_qset_prop(pq, "dds.sec.auth.library.init", "init_authentication");
    dds_qset_prop(pq, "dds.sec.auth.library.finalize", "finalize_authentication");
    dds_qset_prop(pq, "dds.sec.crypto.library.path", (plugin_dir + "/libdds_security_crypto.so").c_str());
    dds_qset_prop(pq, "dds.sec.crypto.library.init", "init_crypto");
    dds_qset_prop(pq, "dds.sec.crypto.library.finalize", "finalize_crypto");
    dds_qset_prop(pq, "dds.sec.access.library.path", (plugin_dir + "/libdds_security_ac.so").c_str());
    dds_qset_prop(pq, "dds.sec.access.library.init", "init_access_control");
    dds_qset_prop(pq, "dds.sec.access.library.finalize", "finalize_access_control");
    dds_qset_prop(pq, "dds.sec.auth.identity_ca", f("identity_ca.pem").c_str());
    dds_qset_prop(pq, "dds.sec.auth.identity_certificate", f(identity + ".pem").c_str());
    dds_qset_prop(pq, "dds.sec.auth.private_key", f(identity + ".key").c_str());
    dds_qset_prop(pq, "dds.sec.access.permissions_ca", f("permissions_ca.pem").c_str());
    dds_qset_prop(pq, "dds.sec.access.governance", f("governance.p7s").c_str());
    dds_qset_prop(pq, "dds.sec.access.permissions", f("permissions_" + permissions + ".p7s").c_str());
  }
  const dds_entity_t pp = dds_create_participant(domain, pq, nullptr);
  dds_delete_qos(pq);
  if (pp < 0) {
    std::printf("rogue: participant refused: %s\n", dds_strretcode(pp));
    return 3;
  }
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  const dds_entity_t tp = dds_create_topic(pp, &telemand_msgs_msg_dds__TeleopCommand__desc, topic.c_str(), q, nullptr);
  if (tp < 0) {
    std::printf("rogue: topic refused: %s\n", dds_strretcode(tp));
    dds_delete(pp);
    return 3;
  }
  const dds_entity_t w = dds_create_writer(pp, tp, q, nullptr);
  dds_delete_qos(q);
  if (w < 0) {
    std::printf("rogue: writer refused: %s\n", dds_strretcode(w));
    dds_delete(pp);
    return 3;
  }
  telemand_msgs_msg_dds__TeleopCommand_ m{};
  m.session = 0x0BADBADBADull;
  m.flags = 1;
  m.p_common_hand[0] = 0.3;  // a goal far from anywhere the operator would send
  m.quat_common_hand[0] = 1.0;
  const auto t0 = std::chrono::steady_clock::now();
  std::uint64_t n = 0;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < duration_s) {
    m.seq = ++n;
    m.send_time_ns = static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
            .count());
    dds_write(w, &m);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  dds_publication_matched_status_t st{};
  dds_get_publication_matched_status(w, &st);
  std::printf("rogue: published %llu samples, matched readers %u\n", static_cast<unsigned long long>(n),
              st.total_count);
  dds_delete(pp);
  return 0;
}
