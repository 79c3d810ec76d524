// telemandctl serve: the rings as a Foxglove WebSocket server (subprotocol foxglove.websocket.v1;
// docs/telemandctl.md "serve"), on Debian's libwebsockets. Read-only: it attaches to the
// segment like `record` and never sends a request to the daemon.
//
// Two threads. The reader thread polls the rings of the channels someone subscribed to (one
// reader per ring, from the next record on; records overwritten before they were read count as
// lost, as in `record`), and appends each new message, framed, to the send queue of every client
// subscribed to its channel. The queues are bounded (--queue-kib, --queue-messages; defaults
// kDefaultQueueBytes, kDefaultQueueMessages per client): a message that does not fit is dropped for that
// client and counted, so a client that does not read costs at most its queue and never slows the
// reader or the other clients. The service thread (main) runs libwebsockets: handshakes, client
// messages, and writing the queues out as each socket becomes writable. One mutex guards the
// clients' queues and subscriptions.
#include <arpa/inet.h>
#include <libwebsockets.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common.hpp"
#include "format.hpp"
#include "serve.hpp"
#include "serve_channels.hpp"
#include "serve_json.hpp"

namespace telemandctl {

namespace {

constexpr const char* kSubprotocol = "foxglove.websocket.v1";
constexpr std::size_t kMaxIncomingMessage = std::size_t{64} * 1024;  // a client message (all its fragments)
constexpr std::size_t kMaxDiscarded = std::size_t{16} << 20;         // an oversized message read to its end
constexpr std::size_t kDefaultQueueBytes = std::size_t{8} << 20;
constexpr std::size_t kDefaultQueueMessages = 16384;
constexpr std::size_t kMaxClients = 32;
constexpr std::size_t kMaxSubscriptionsPerMessage = 1024;
constexpr std::size_t kMaxRecordsPerDrain = 1024;
constexpr std::size_t kWriteBatch = std::size_t{64} * 1024;  // bytes framed into one write
constexpr double kLivenessPeriodS = 0.1;

enum StatusLevel { kInfo = 0, kWarning = 1, kError = 2 };

struct ServeOptions {
  long port = 8765;
  std::string bind = "127.0.0.1";
  long poll_ms = 1;
  std::size_t queue_bytes = kDefaultQueueBytes;
  std::size_t queue_messages = kDefaultQueueMessages;
  channels::Encoding encoding = channels::Encoding::kCdr;
};

ServeOptions parse(const Options& opt) {
  ServeOptions s;
  ArgCursor args("serve", opt.args);
  while (!args.done()) {
    if (auto p = args.option("--port")) {
      s.port = parse_long("serve", "--port", *p, 0, 65535);
    } else if (auto b = args.option("--bind")) {
      in6_addr a6{};
      in_addr a4{};
      if (inet_pton(AF_INET, b->c_str(), &a4) != 1 && inet_pton(AF_INET6, b->c_str(), &a6) != 1) {
        throw CtlError(kExitUsage,
                       "serve: --bind expects a numeric IPv4 or IPv6 address (e.g. 127.0.0.1, 0.0.0.0), "
                       "found '" +
                           *b + "'");
      }
      s.bind = *b;
    } else if (auto e = args.option("--encoding")) {
      s.encoding = channels::parse_encoding(*e, "serve: --encoding");
    } else if (auto q = args.option("--poll-ms")) {
      s.poll_ms = parse_long("serve", "--poll-ms", *q, 1, 1000);
    } else if (auto qb = args.option("--queue-kib")) {
      s.queue_bytes = static_cast<std::size_t>(parse_long("serve", "--queue-kib", *qb, 64, 1L << 20)) * 1024u;
    } else if (auto qm = args.option("--queue-messages")) {
      s.queue_messages = static_cast<std::size_t>(parse_long("serve", "--queue-messages", *qm, 16, 1L << 20));
    } else {
      args.unexpected();
    }
  }
  return s;
}

bool is_loopback(const std::string& addr) {
  return addr.rfind("127.", 0) == 0 || addr == "::1";
}

/// RFC 6455 5.2 frame header of a server message (FIN, not masked, no extensions in use).
void append_frame_header(std::string& out, bool binary, std::size_t n) {
  out += static_cast<char>(0x80 | (binary ? 0x2 : 0x1));
  if (n < 126) {
    out += static_cast<char>(n);
  } else if (n <= 0xFFFF) {
    out += static_cast<char>(126);
    out += static_cast<char>(n >> 8);
    out += static_cast<char>(n & 0xFF);
  } else {
    out += static_cast<char>(127);
    for (int i = 7; i >= 0; --i) out += static_cast<char>((static_cast<std::uint64_t>(n) >> (8 * i)) & 0xFF);
  }
}

struct Client {
  std::uint64_t number = 0;  // 1, 2, ... in connection order (log lines)
  std::string peer;
  lws* wsi = nullptr;  // used by the service thread only
  // Guarded by Server::mutex_:
  // The send queue: messages framed (RFC 6455) back to back after LWS_PRE bytes of headroom, and
  // the part of the previous queue still being written (in flight, counted against the limits).
  std::string pending;
  std::size_t pending_messages = 0;
  std::size_t inflight_bytes = 0, inflight_messages = 0;
  std::vector<std::int64_t> sub_of_channel;  // subscription id per channel, -1 when not subscribed
  std::uint64_t sent = 0, dropped = 0, dropped_bytes = 0;
  bool close_after_flush = false;  // set: no new messages; close once the queue is on the wire
  bool close_armed = false;        // the queue was empty at a writable callback: close at the next
  // Service thread only: the queue being written (taken from pending), and how far.
  std::string writing;
  std::size_t written = 0;
  // Service thread only: the client message being received (fragments joined).
  std::string rx;
  bool rx_binary = false;
  bool rx_overflow = false;
  std::size_t rx_discarded = 0;  // bytes of an oversized message read and dropped
};

/// lws' per-session storage holds a pointer to the client.
struct Session {
  Client* client;
};

void append_json_string(std::string& out, std::string_view s) {
  JsonWriter w(out);
  w.value(s);
}

class Server {
 public:
  Server(const Attached& a, ServeChannels channels, const ServeOptions& opt)
      : attached_(a),
        channels_(std::move(channels)),
        opt_(opt),
        subscribers_(channels_.channels.size(), 0),
        lost_closed_(channels_.channels.size(), 0),
        sources_(channels_.channels.size()) {}

  int run();

  // libwebsockets callback for the foxglove.websocket.v1 protocol.
  static int callback(lws* wsi, lws_callback_reasons reason, void* user, void* in, std::size_t len);

 private:
  int on_event(lws* wsi, lws_callback_reasons reason, Session* session, void* in, std::size_t len);
  void on_established(lws* wsi, Session* session);
  void on_closed(Session* session);
  int on_writeable(lws* wsi, Client& c);
  int on_receive(lws* wsi, Client& c, const char* in, std::size_t len);
  void handle_text(Client& c, const std::string& text);
  void handle_subscribe(Client& c, const serve_json::Value& msg);
  void handle_unsubscribe(Client& c, const serve_json::Value& msg);

  // Call with mutex_ held. False (and counted as dropped) when the queue is full.
  bool has_room_locked(Client& c, std::size_t size) const;
  bool enqueue_text_locked(Client& c, const std::string& json);
  void send_status(Client& c, StatusLevel level, const std::string& message);
  std::string server_info_json() const;
  std::string advertise_json() const;

  void reader_loop();
  void publish(const ServeBatch& batch);
  void log_client_end(const Client& c) const;

  const Attached& attached_;
  ServeChannels channels_;
  ServeOptions opt_;
  lws_context* context_ = nullptr;

  std::mutex mutex_;
  std::list<Client> clients_;  // guarded by mutex_ (stable addresses: sessions point into it)
  std::uint64_t next_client_ = 1;
  std::atomic<bool> stop_{false};
  std::string stop_message_;  // set by the reader thread before stop_ (daemon gone)
  // Clients subscribed per channel (guarded by mutex_); the reader reads a ring only while its
  // channel has a subscriber, so unwatched channels cost nothing.
  std::vector<int> subscribers_;
  std::vector<std::uint64_t> lost_closed_;             // reader thread: lost counts of readers since closed
  std::vector<std::unique_ptr<ServeSource>> sources_;  // reader thread: per channel, null unwatched
};

int Server::callback(lws* wsi, lws_callback_reasons reason, void* user, void* in, std::size_t len) {
  auto* server = static_cast<Server*>(lws_context_user(lws_get_context(wsi)));
  if (server == nullptr) return lws_callback_http_dummy(wsi, reason, user, in, len);
  return server->on_event(wsi, reason, static_cast<Session*>(user), in, len);
}

int Server::on_event(lws* wsi, lws_callback_reasons reason, Session* session, void* in, std::size_t len) {
  switch (reason) {
    case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION: {
      std::lock_guard<std::mutex> lock(mutex_);
      return clients_.size() >= kMaxClients ? 1 : 0;  // nonzero refuses the handshake
    }
    case LWS_CALLBACK_ESTABLISHED:
      on_established(wsi, session);
      return 0;
    case LWS_CALLBACK_CLOSED:
      on_closed(session);
      return 0;
    case LWS_CALLBACK_SERVER_WRITEABLE:
      if (session == nullptr || session->client == nullptr) return 0;
      return on_writeable(wsi, *session->client);
    case LWS_CALLBACK_RECEIVE:
      if (session == nullptr || session->client == nullptr) return -1;
      return on_receive(wsi, *session->client, static_cast<const char*>(in), len);
    case LWS_CALLBACK_EVENT_WAIT_CANCELLED: {
      // The reader queued messages (or asks to stop): ask for a write on every client with data.
      std::lock_guard<std::mutex> lock(mutex_);
      for (Client& c : clients_) {
        if (c.wsi != nullptr && !c.pending.empty()) lws_callback_on_writable(c.wsi);
      }
      return 0;
    }
    default:
      return lws_callback_http_dummy(wsi, reason, session, in, len);
  }
}

void Server::on_established(lws* wsi, Session* session) {
  char peer[128] = "?";
  lws_get_peer_simple(wsi, peer, sizeof peer);
  std::lock_guard<std::mutex> lock(mutex_);
  Client& c = clients_.emplace_back();
  c.number = next_client_++;
  c.peer = peer;
  c.wsi = wsi;
  c.sub_of_channel.assign(channels_.channels.size(), -1);
  session->client = &c;
  enqueue_text_locked(c, server_info_json());
  enqueue_text_locked(c, advertise_json());
  std::fprintf(stderr, "serve: client %llu connected from %s\n", static_cast<unsigned long long>(c.number), peer);
  lws_callback_on_writable(wsi);
}

void Server::on_closed(Session* session) {
  if (session == nullptr || session->client == nullptr) return;
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = clients_.begin(); it != clients_.end(); ++it) {
    if (&*it == session->client) {
      for (std::size_t ch = 0; ch < it->sub_of_channel.size(); ++ch) {
        if (it->sub_of_channel[ch] >= 0) --subscribers_[ch];
      }
      log_client_end(*it);
      clients_.erase(it);
      break;
    }
  }
  session->client = nullptr;
}

void Server::log_client_end(const Client& c) const {
  std::fprintf(stderr,
               "serve: client %llu (%s) closed: sent %llu messages, dropped %llu messages (%llu bytes) "
               "with its send queue full\n",
               static_cast<unsigned long long>(c.number), c.peer.c_str(), static_cast<unsigned long long>(c.sent),
               static_cast<unsigned long long>(c.dropped), static_cast<unsigned long long>(c.dropped_bytes));
}

int Server::on_writeable(lws* wsi, Client& c) {
  // The queue is written kWriteBatch bytes per call (one system call for many messages); lws
  // keeps what the socket does not take and calls back writable once it is sent. When the queue
  // being written is done, the pending one is taken (swapped: both buffers are reused).
  if (c.written >= c.writing.size()) {
    std::lock_guard<std::mutex> lock(mutex_);
    c.writing.clear();
    std::swap(c.writing, c.pending);
    c.written = c.writing.empty() ? 0 : LWS_PRE;
    c.sent += c.pending_messages;
    c.inflight_messages = c.pending_messages;
    c.pending_messages = 0;
    c.inflight_bytes = c.writing.size() - c.written;
  }
  if (c.written < c.writing.size()) {
    const std::size_t n = std::min(kWriteBatch, c.writing.size() - c.written);
    // The LWS_PRE bytes before p are headroom or bytes already written: lws may use them.
    auto* p = reinterpret_cast<unsigned char*>(c.writing.data()) + c.written;
    if (lws_write(wsi, p, n, LWS_WRITE_RAW) < static_cast<int>(n)) return -1;
    c.written += n;
    std::lock_guard<std::mutex> lock(mutex_);
    c.inflight_bytes -= n;
    if (c.written >= c.writing.size()) c.inflight_messages = 0;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (c.written < c.writing.size() || !c.pending.empty()) {
    lws_callback_on_writable(wsi);
  } else if (c.close_after_flush && !c.close_armed) {
    // lws calls back writable only once what it buffered from the last write is sent: close then.
    c.close_armed = true;
    lws_callback_on_writable(wsi);
  } else if (c.close_after_flush) {
    static const char kReason[] = "message too large";
    lws_close_reason(wsi, LWS_CLOSE_STATUS_MESSAGE_TOO_LARGE,
                     reinterpret_cast<unsigned char*>(const_cast<char*>(kReason)), sizeof kReason - 1);
    return -1;
  }
  return 0;
}

int Server::on_receive(lws* wsi, Client& c, const char* in, std::size_t len) {
  if (c.close_after_flush) return 0;  // closing: nothing more is read
  if (lws_is_first_fragment(wsi) != 0) {
    c.rx.clear();
    c.rx_binary = lws_frame_is_binary(wsi) != 0;
    c.rx_overflow = false;
    c.rx_discarded = 0;
  }
  if (c.rx_overflow) {
    c.rx_discarded += len;
    if (c.rx_discarded > kMaxDiscarded) return -1;  // an endless message: closed without an answer
  } else {
    if (c.rx.size() + len + lws_remaining_packet_payload(wsi) > kMaxIncomingMessage) {
      c.rx_overflow = true;  // the rest of this message is read and discarded
      c.rx.clear();
      c.rx.shrink_to_fit();
    } else {
      c.rx.append(in, len);
    }
  }
  if (lws_is_final_fragment(wsi) == 0 || lws_remaining_packet_payload(wsi) != 0) return 0;
  if (c.rx_overflow) {
    // Answered once the whole message is read, so that no unread input makes the close a reset.
    std::lock_guard<std::mutex> lock(mutex_);
    send_status(c, kError, strf("message larger than %zu bytes; closing the connection", kMaxIncomingMessage));
    c.close_after_flush = true;
    lws_callback_on_writable(wsi);
    return 0;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (c.rx_binary) {
    send_status(c, kError,
                "binary client messages are not supported (read-only server: no clientPublish, no services)");
  } else {
    handle_text(c, c.rx);
  }
  c.rx.clear();
  if (!c.pending.empty()) lws_callback_on_writable(wsi);
  return 0;
}

void Server::handle_text(Client& c, const std::string& text) {
  serve_json::Value msg;
  try {
    msg = serve_json::parse(text);
  } catch (const serve_json::ParseError& e) {
    send_status(c, kError, strf("bad JSON at byte %zu: %s", e.offset, e.what.c_str()));
    return;
  }
  const serve_json::Value* op = msg.find("op");
  if (msg.kind != serve_json::Value::Kind::kObject) {
    send_status(c, kError, std::string("a client message must be a JSON object, found ") + kind_name(msg.kind));
    return;
  }
  if (op == nullptr || op->kind != serve_json::Value::Kind::kString) {
    send_status(c, kError, "a client message needs a string field \"op\"");
    return;
  }
  if (op->string == "subscribe") {
    handle_subscribe(c, msg);
  } else if (op->string == "unsubscribe") {
    handle_unsubscribe(c, msg);
  } else if (op->string == "advertise" || op->string == "unadvertise") {
    send_status(c, kError,
                "op \"" + op->string +
                    "\" needs the clientPublish capability, which this read-only server "
                    "does not have");
  } else {
    std::string shown = op->string.substr(0, 64);
    send_status(c, kError, "unknown or unsupported op \"" + shown + "\" (this server supports subscribe, unsubscribe)");
  }
}

void Server::handle_subscribe(Client& c, const serve_json::Value& msg) {
  const serve_json::Value* subs = msg.find("subscriptions");
  if (subs == nullptr || subs->kind != serve_json::Value::Kind::kArray) {
    send_status(c, kError, "subscribe: expected an array \"subscriptions\"");
    return;
  }
  if (subs->array.size() > kMaxSubscriptionsPerMessage) {
    send_status(c, kError,
                strf("subscribe: %zu subscriptions in one message, at most %zu", subs->array.size(),
                     kMaxSubscriptionsPerMessage));
    return;
  }
  std::string problems;
  std::size_t n_problems = 0;
  for (const serve_json::Value& s : subs->array) {
    const serve_json::Value* id = s.find("id");
    const serve_json::Value* channel = s.find("channelId");
    std::string problem;
    if (id == nullptr || channel == nullptr || !id->is_uint32() || !channel->is_uint32()) {
      problem = "each subscription needs integer \"id\" and \"channelId\" in [0, 2^32)";
    } else if (channel->number >= static_cast<double>(channels_.channels.size())) {
      problem = strf("channel %.0f does not exist (channels 0..%zu)", channel->number, channels_.channels.size() - 1);
    } else {
      const auto ch = static_cast<std::size_t>(channel->number);
      const auto sid = static_cast<std::int64_t>(id->number);
      bool id_used = false;
      for (std::int64_t used : c.sub_of_channel) id_used = id_used || used == sid;
      if (id_used) {
        problem = strf("subscription id %lld is already in use", static_cast<long long>(sid));
      } else if (c.sub_of_channel[ch] >= 0) {
        problem = strf("channel %zu is already subscribed (subscription %lld); one subscription per channel", ch,
                       static_cast<long long>(c.sub_of_channel[ch]));
      } else {
        c.sub_of_channel[ch] = sid;
        ++subscribers_[ch];
      }
    }
    if (!problem.empty()) {
      if (n_problems < 8) problems += (problems.empty() ? "" : "; ") + problem;
      ++n_problems;
    }
  }
  if (n_problems > 0) {
    if (n_problems > 8) problems += strf("; and %zu more", n_problems - 8);
    send_status(c, kError, "subscribe: " + problems);
  }
}

void Server::handle_unsubscribe(Client& c, const serve_json::Value& msg) {
  const serve_json::Value* ids = msg.find("subscriptionIds");
  if (ids == nullptr || ids->kind != serve_json::Value::Kind::kArray) {
    send_status(c, kError, "unsubscribe: expected an array \"subscriptionIds\"");
    return;
  }
  std::size_t unknown = 0;
  for (const serve_json::Value& id : ids->array) {
    bool found = false;
    if (id.is_uint32()) {
      for (std::size_t ch = 0; ch < c.sub_of_channel.size(); ++ch) {
        if (c.sub_of_channel[ch] == static_cast<std::int64_t>(id.number)) {
          c.sub_of_channel[ch] = -1;
          --subscribers_[ch];
          found = true;
        }
      }
    }
    if (!found) ++unknown;
  }
  if (unknown > 0) send_status(c, kWarning, strf("unsubscribe: %zu subscription id(s) not subscribed", unknown));
}

bool Server::has_room_locked(Client& c, std::size_t size) const {
  const std::size_t queued = (c.pending.empty() ? 0 : c.pending.size() - LWS_PRE) + c.inflight_bytes;
  if (c.pending_messages + c.inflight_messages >= opt_.queue_messages || queued + size > opt_.queue_bytes) {
    ++c.dropped;
    c.dropped_bytes += size;
    return false;
  }
  if (c.pending.empty()) c.pending.assign(LWS_PRE, '\0');
  ++c.pending_messages;
  return true;
}

bool Server::enqueue_text_locked(Client& c, const std::string& json) {
  if (!has_room_locked(c, json.size())) return false;
  append_frame_header(c.pending, false, json.size());
  c.pending += json;
  return true;
}

void Server::send_status(Client& c, StatusLevel level, const std::string& message) {
  std::string json = strf("{\"op\":\"status\",\"level\":%d,\"message\":", static_cast<int>(level));
  append_json_string(json, message);
  json += '}';
  enqueue_text_locked(c, json);
}

std::string Server::server_info_json() const {
  std::string out;
  JsonWriter w(out);
  w.begin_object();
  w.field("op", "serverInfo");
  w.field("name", "telemand " + attached_.instance);
  w.key("capabilities");
  w.begin_array();
  w.end_array();
  w.key("metadata");
  w.begin_object();
  w.field("instance", attached_.instance);
  w.field("timestamps", "CLOCK_MONOTONIC (the records' stamp_ns)");
  w.end_object();
  w.field("sessionId", std::to_string(attached_.segment.header().owner_pid));
  w.end_object();
  return out;
}

std::string Server::advertise_json() const {
  std::string out;
  JsonWriter w(out);
  w.begin_object();
  w.field("op", "advertise");
  w.key("channels");
  w.begin_array();
  for (const ServeChannel& ch : channels_.channels) {
    w.begin_object();
    w.field("id", ch.id);
    w.field("topic", ch.topic);
    w.field("encoding", ch.message_encoding);
    w.field("schemaName", ch.schema_name);
    w.field("schemaEncoding", ch.schema_encoding);
    w.field("schema", ch.schema);
    w.end_object();
  }
  w.end_array();
  w.end_object();
  return out;
}

void Server::publish(const ServeBatch& batch) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (Client& c : clients_) {
    if (c.close_after_flush) continue;
    for (const ServeBatch::Entry& e : batch.entries) {
      const std::int64_t sub = c.sub_of_channel[e.channel];
      if (sub < 0) continue;
      const std::size_t size = 1 + 4 + 8 + e.size;
      if (!has_room_locked(c, size)) continue;
      // Message Data (opcode 0x01): uint32 subscription id, uint64 timestamp, payload; little-endian.
      append_frame_header(c.pending, true, size);
      char head[13];
      head[0] = 0x01;
      const auto sid = static_cast<std::uint32_t>(sub);
      for (int i = 0; i < 4; ++i) head[1 + i] = static_cast<char>((sid >> (8 * i)) & 0xFF);
      for (int i = 0; i < 8; ++i) head[5 + i] = static_cast<char>((e.stamp_ns >> (8 * i)) & 0xFF);
      c.pending.append(head, sizeof head);
      c.pending.append(batch.bytes, e.offset, e.size);
    }
  }
}

void Server::reader_loop() {
  ServeBatch batch;
  const double poll_s = static_cast<double>(opt_.poll_ms) * 1e-3;
  std::uint64_t next_liveness_ns = monotonic_ns();
  std::vector<int> watched(channels_.channels.size(), 0);
  while (!stop_.load()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      watched = subscribers_;
    }
    batch.clear();
    for (std::size_t i = 0; i < sources_.size(); ++i) {
      if (watched[i] > 0 && sources_[i] == nullptr) {
        sources_[i] = channels_.open(i);  // from the next record on
      } else if (watched[i] == 0 && sources_[i] != nullptr) {
        lost_closed_[i] += sources_[i]->lost();
        sources_[i].reset();
      }
      if (sources_[i] == nullptr) continue;
      while (sources_[i]->drain(batch, kMaxRecordsPerDrain) == kMaxRecordsPerDrain) {
      }
    }
    if (!batch.entries.empty()) publish(batch);
    const std::uint64_t now = monotonic_ns();
    if (now >= next_liveness_ns) {
      next_liveness_ns = now + static_cast<std::uint64_t>(kLivenessPeriodS * 1e9);
      if (stop_requested()) {
        stop_.store(true);
      } else if (daemon_gone(liveness(attached_))) {
        stop_message_ = strf("serve: daemon pid %d of instance '%s' went away", attached_.segment.header().owner_pid,
                             attached_.instance.c_str());
        stop_.store(true);
      }
    }
    lws_cancel_service(context_);
    if (!stop_.load()) sleep_s(poll_s);
  }
  lws_cancel_service(context_);
}

void lws_log_to_stderr(int level, const char* line) {
  std::fprintf(stderr, "serve: libwebsockets %s: %s", (level & LLL_ERR) != 0 ? "error" : "warning", line);
}

int Server::run() {
  lws_set_log_level(LLL_ERR | LLL_WARN, lws_log_to_stderr);
  static const lws_protocols kProtocols[] = {
      {kSubprotocol, &Server::callback, sizeof(Session), 4096, 0, nullptr, 0},
      {nullptr, nullptr, 0, 0, 0, nullptr, 0},
  };
  lws_context_creation_info info{};
  info.port = static_cast<int>(opt_.port);
  info.iface = opt_.bind.c_str();
  info.protocols = kProtocols;
  info.user = this;
  info.options = LWS_SERVER_OPTION_VALIDATE_UTF8 | LWS_SERVER_OPTION_DISABLE_IPV6;
  if (opt_.bind.find(':') != std::string::npos)
    info.options &= ~static_cast<std::uint64_t>(LWS_SERVER_OPTION_DISABLE_IPV6);
  info.timeout_secs = 10;
  context_ = lws_create_context(&info);
  if (context_ == nullptr) {
    throw CtlError(kExitFailure, strf("serve: cannot listen on %s:%ld (address in use or not available?)",
                                      opt_.bind.c_str(), opt_.port));
  }
  lws_vhost* vhost = lws_get_vhost_by_name(context_, "default");
  const int port = vhost != nullptr ? lws_get_vhost_listen_port(vhost) : static_cast<int>(opt_.port);
  if (!is_loopback(opt_.bind)) {
    std::fprintf(stderr, "serving UNAUTHENTICATED telemetry on %s:%d (anyone who can reach it can read it)\n",
                 opt_.bind.c_str(), port);
  }
  std::fprintf(stderr, "serve: instance '%s', %zu channels, ws://%s:%d (subprotocol %s)\n", attached_.instance.c_str(),
               channels_.channels.size(), opt_.bind.c_str(), port, kSubprotocol);
  std::fflush(stderr);

  std::thread reader([this] { reader_loop(); });
  while (!stop_.load()) {
    if (lws_service(context_, 0) < 0) break;
  }
  stop_.store(true);
  reader.join();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const Client& c : clients_) log_client_end(c);
  }
  lws_context_destroy(context_);
  context_ = nullptr;
  std::uint64_t lost = 0;
  std::string per_ring;
  for (std::size_t i = 0; i < sources_.size(); ++i) {
    const std::uint64_t l = lost_closed_[i] + (sources_[i] != nullptr ? sources_[i]->lost() : 0);
    lost += l;
    if (l != 0)
      per_ring += strf("%s%s %llu", per_ring.empty() ? "" : ", ", channels_.channels[i].ring.c_str(),
                       static_cast<unsigned long long>(l));
  }
  if (!stop_message_.empty()) std::fprintf(stderr, "%s\n", stop_message_.c_str());
  std::fprintf(stderr, "serve: stopped; records lost in the rings (overwritten before read): %llu%s%s%s\n",
               static_cast<unsigned long long>(lost), per_ring.empty() ? "" : " (", per_ring.c_str(),
               per_ring.empty() ? "" : ")");
  return kExitOk;
}

}  // namespace

int cmd_serve(const Options& opt) {
  const ServeOptions s = parse(opt);
  const Attached a = attach_daemon(opt.instance, true);
  ServeChannels channels = serve_channels_of(a, s.encoding);
  if (channels.channels.empty())
    throw CtlError(kExitFailure, "serve: instance '" + a.instance + "' has no known rings");
  install_stop_signals();
  Server server(a, std::move(channels), s);
  return server.run();
}

}  // namespace telemandctl
