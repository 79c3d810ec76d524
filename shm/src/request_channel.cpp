// telemandctl -> daemon request queue in its own group-writable segment (docs/shm.md "Requests").
#include "telemand/shm/clock.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::shm {
RequestChannel::RequestChannel(Segment segment) : segment_(std::move(segment)) {
  ring_ = segment_.ring(kRequestsRing, record_fingerprint<Request>());
}

std::string RequestChannel::object_name(const std::string& instance) {
  return Segment::object_name(instance) + ".req";
}

RequestChannel RequestChannel::create(const std::string& instance, unsigned mode) {
  const std::vector<RingSpec> rings = {RingSpec::of<Request>(kRequestsRing, kRequestsCapacity, /*multi_writer=*/true)};
  RequestChannel channel(Segment::create_object(object_name(instance), instance, rings, mode));
  channel.reader_ = RingReader<Request>(channel.ring_, /*from_oldest=*/false);
  return channel;
}

RequestChannel RequestChannel::attach(const std::string& instance) {
  RequestChannel channel(Segment::attach_object(object_name(instance), instance, /*writable=*/true));
  channel.writer_ = RingWriter<Request>(channel.ring_);
  return channel;
}

bool RequestChannel::try_pop(Request& out, std::uint64_t stall_timeout_ns) noexcept {
  if (!ring_.valid()) return false;
  if (reader_.try_read(out) == RingReader<Request>::Result::kOk) {
    stalled_ticket_ = ~std::uint64_t{0};
    return true;
  }
  // relaxed: only tells whether a ticket is taken but unfinished; the slot seq decides the rest
  const std::uint64_t taken = ring_.header()->write_index.load(std::memory_order_relaxed);
  const std::uint64_t next = reader_.next_index();
  if (next >= taken) return false;
  // A sender took ticket `next` but has not completed it (killed or stopped mid-send). Give it
  // stall_timeout_ns, then skip it so one dead telemandctl cannot block all later requests.
  const std::uint64_t now = monotonic_ns();
  if (stalled_ticket_ != next) {
    stalled_ticket_ = next;
    stalled_since_ns_ = now;
    return false;
  }
  if (now - stalled_since_ns_ < stall_timeout_ns || !reader_.skip_stalled()) return false;
  stalled_ticket_ = ~std::uint64_t{0};
  return reader_.try_read(out) == RingReader<Request>::Result::kOk;
}

bool RequestChannel::send(const Request& request) noexcept {
  if (!ring_.valid()) return false;
  // acquire: pairs with the daemon's release store of the state
  if (segment_.header().state.load(std::memory_order_acquire) == static_cast<std::uint32_t>(SegmentState::kStopped)) {
    return false;
  }
  writer_.publish(request);
  return true;
}

}  // namespace telemand::shm
