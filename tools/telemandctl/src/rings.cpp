// telemandctl rings: the segment's ring directory with record types and publish counts.
#include <cstdio>
#include <string>

#include "common.hpp"
#include "format.hpp"
#include "record_types.hpp"
#include "telemand/shm/json_writer.hpp"

namespace telemandctl {

namespace shm = telemand::shm;

int cmd_rings(const Options& opt) {
  ArgCursor args("rings", opt.args);
  if (!args.done()) args.unexpected();
  const Attached a = attach_daemon(opt.instance, false);
  const auto dir = a.segment.directory();
  std::string out;
  JsonWriter w(out);
  if (opt.json) {
    w.begin_object();
    w.field("instance", a.instance);
    w.field("owner_alive", a.segment.owner_alive());
    w.key("rings");
    w.begin_array();
  } else {
    out += strf("%-24s %-15s %8s %9s %-7s %12s\n", "ring", "record", "size", "capacity", "writers", "published");
  }
  for (const auto& e : dir) {
    const std::string name = entry_name(e);
    const RecordType* type = record_type_of(e);
    const std::string type_name =
        type != nullptr ? type->name : strf("unknown:0x%016llx", static_cast<unsigned long long>(e.type_fingerprint));
    // acquire: pairs with the writer's release of its ticket; only a count is shown.
    const std::uint64_t published = a.segment.ring(name).header()->write_index.load(std::memory_order_acquire);
    const bool multi = (e.flags & 1u) != 0;
    if (opt.json) {
      w.begin_object();
      w.field("name", name);
      w.field("record", type_name);
      w.field("record_size", e.record_size);
      w.field("capacity", e.capacity);
      w.field("multi_writer", multi);
      w.field("published", published);
      w.end_object();
    } else {
      out += strf("%-24s %-15s %8u %9u %-7s %12llu\n", name.c_str(), type_name.c_str(), e.record_size, e.capacity,
                  multi ? "multi" : "single", static_cast<unsigned long long>(published));
    }
  }
  if (opt.json) {
    w.end_array();
    w.end_object();
    out += '\n';
  }
  write_stdout(out, "rings");
  if (!a.segment.owner_alive()) throw CtlError(kExitNoDaemon, stale_message(a));
  return kExitOk;
}

}  // namespace telemandctl
