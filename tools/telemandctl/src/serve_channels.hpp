// The channels `telemandctl serve` offers: one per ring of the attached segment whose record
// type this build knows, with the topic, schema and message encoding of the MCAP recording
// (channels.hpp: the same topics, schemas and message bytes), and a reader per ring that turns
// new records into message payloads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "channels.hpp"
#include "common.hpp"

namespace telemandctl {

struct ServeChannel {
  std::uint32_t id = 0;  // the Foxglove channel id: the index in ServeChannels::channels
  std::string ring;      // "sample.avatar_left"
  std::string topic;
  std::string message_encoding;  // "cdr"
  std::string schema_name;
  std::string schema_encoding;  // "ros2msg"
  std::string schema;           // schema text
};

/// Messages read in one poll, in one flat buffer (no allocation per record once warmed up).
struct ServeBatch {
  struct Entry {
    std::uint32_t channel;
    std::uint64_t stamp_ns;
    std::size_t offset, size;  // into bytes
  };
  std::string bytes;
  std::vector<Entry> entries;
  void clear() {
    bytes.clear();
    entries.clear();
  }
};

class ServeSource {
 public:
  virtual ~ServeSource() = default;
  /// Appends at most max_records messages of this ring to the batch; returns how many.
  virtual std::size_t drain(ServeBatch& batch, std::size_t max_records) = 0;
  /// Records overwritten in the ring before they were read.
  virtual std::uint64_t lost() const = 0;
};

struct ServeChannels {
  std::vector<ServeChannel> channels;
  std::vector<channels::Channel> defs;  // defs[i] describes channels[i]
  const telemand::shm::Segment* segment = nullptr;
  /// A reader of channel i's ring from the next record published on.
  std::unique_ptr<ServeSource> open(std::size_t i) const;
};

/// Every known ring of the segment (channels::channels_of, directory order), in `encoding`.
ServeChannels serve_channels_of(const Attached& a, channels::Encoding encoding);

}  // namespace telemandctl
