// The record types telemandctl knows, recognised by a ring's directory type_fingerprint, and
// type-erased ring readers that turn records into CSV rows.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "telemand/shm/segment.hpp"

namespace telemandctl {

/// Reads one ring from the next record on and appends CSV rows ("<ring>,<fields...>\n").
class CsvSource {
 public:
  virtual ~CsvSource() = default;
  /// Appends at most max_records rows to out; returns how many.
  virtual std::size_t drain(std::string& out, std::size_t max_records) = 0;
  virtual std::uint64_t lost() const = 0;
  const std::string& ring_name() const { return ring_name_; }
  std::uint64_t count() const { return count_; }

 protected:
  explicit CsvSource(std::string ring_name) : ring_name_(std::move(ring_name)) {}
  std::string ring_name_;
  std::uint64_t count_ = 0;
};

struct RecordType {
  const char* name;  // C++ type name, e.g. "ArmSample"
  std::uint64_t fingerprint;
  std::uint32_t size;
  std::string csv_header;  // "ring,<columns>" without newline
  std::unique_ptr<CsvSource> (*make_source)(telemand::shm::RawRing ring, std::string ring_name);
};

/// ArmSample, TeleopCommand, AvatarFeedback, SimProbe, DaemonStatus, Event, LinkQuality.
const std::vector<RecordType>& known_record_types();
/// The known type whose fingerprint and size match the ring's, or nullptr.
const RecordType* record_type_of(const telemand::shm::RingDirectoryEntry& entry);

}  // namespace telemandctl
