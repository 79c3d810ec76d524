#include "serve_channels.hpp"

#include "fields.hpp"
#include "record_types.hpp"
#include "visitors.hpp"

namespace telemandctl {

namespace shm = telemand::shm;

namespace {

// Interim encoding (JSON) until the channel module of the MCAP recording is merged.
template <class T>
class JsonServeSource final : public ServeSource {
 public:
  JsonServeSource(shm::RawRing ring, std::uint32_t channel) : reader_(ring, false), channel_(channel) {}
  std::size_t drain(ServeBatch& batch, std::size_t max_records) override {
    std::size_t n = 0;
    while (n < max_records && reader_.try_read(record_) == shm::RingReader<T>::Result::kOk) {
      const std::size_t offset = batch.bytes.size();
      JsonWriter w(batch.bytes);
      w.begin_object();
      JsonVisitor v{w};
      fields::visit(record_, v);
      w.end_object();
      batch.entries.push_back({channel_, record_.stamp_ns, offset, batch.bytes.size() - offset});
      ++n;
    }
    return n;
  }
  std::uint64_t lost() const override { return reader_.lost(); }

 private:
  shm::RingReader<T> reader_;
  std::uint32_t channel_;
  T record_{};
};

template <class T>
bool add_if(const Attached& a, const shm::RingDirectoryEntry& e, ServeChannels& out) {
  if (!carries<T>(e)) return false;
  ServeChannel c;
  c.id = static_cast<std::uint32_t>(out.channels.size());
  c.ring = entry_name(e);
  c.topic = "/telemand/" + c.ring;
  c.message_encoding = "json";
  c.schema_name = std::string("telemand/") + fields::RecordName<T>::kName;
  c.schema_encoding = "jsonschema";
  c.schema = R"({"type":"object"})";
  out.sources.push_back(std::make_unique<JsonServeSource<T>>(a.segment.ring(c.ring), c.id));
  out.channels.push_back(std::move(c));
  return true;
}

}  // namespace

ServeChannels open_serve_channels(const Attached& a) {
  ServeChannels out;
  for (const auto& e : a.segment.directory()) {
    (void)(add_if<shm::ArmSample>(a, e, out) || add_if<shm::TeleopCommand>(a, e, out) ||
           add_if<shm::AvatarFeedback>(a, e, out) || add_if<shm::SimProbe>(a, e, out) ||
           add_if<shm::DaemonStatus>(a, e, out) || add_if<shm::Event>(a, e, out) ||
           add_if<shm::LinkQuality>(a, e, out) || add_if<shm::DeviceTable>(a, e, out));
  }
  return out;
}

}  // namespace telemandctl
