#include "serve_channels.hpp"

#include "channels.hpp"

namespace telemandctl {

namespace {

/// One ring through the recording's channel reader (channels.hpp): the same message bytes as MCAP.
class ChannelSource final : public ServeSource {
 public:
  ChannelSource(std::unique_ptr<channels::ChannelReader> reader, std::uint32_t channel)
      : reader_(std::move(reader)), channel_(channel) {}
  std::size_t drain(ServeBatch& batch, std::size_t max_records) override {
    std::size_t n = 0;
    std::uint64_t stamp_ns = 0;
    while (n < max_records && reader_->next(message_, stamp_ns)) {
      batch.entries.push_back({channel_, stamp_ns, batch.bytes.size(), message_.size()});
      batch.bytes += message_;
      ++n;
    }
    return n;
  }
  std::uint64_t lost() const override { return reader_->lost(); }

 private:
  std::unique_ptr<channels::ChannelReader> reader_;
  std::uint32_t channel_;
  std::string message_;  // reused
};

}  // namespace

std::unique_ptr<ServeSource> ServeChannels::open(std::size_t i) const {
  return std::make_unique<ChannelSource>(defs[i].open(*segment), channels[i].id);
}

ServeChannels serve_channels_of(const Attached& a, channels::Encoding encoding) {
  ServeChannels out;
  out.segment = &a.segment;
  out.defs = channels::channels_of(a.segment.directory(), encoding);
  for (const channels::Channel& ch : out.defs) {
    ServeChannel c;
    c.id = static_cast<std::uint32_t>(out.channels.size());
    c.ring = ch.ring;
    c.topic = ch.topic;
    c.message_encoding = ch.message_encoding;
    c.schema_name = ch.schema->name;
    c.schema_encoding = ch.schema->encoding;
    c.schema = ch.schema->data;
    out.channels.push_back(std::move(c));
  }
  return out;
}

}  // namespace telemandctl
