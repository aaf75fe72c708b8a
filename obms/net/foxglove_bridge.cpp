// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio
// scheduler once it is inlined here (as in obms/daemon.cpp).
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include "obms/net/foxglove_bridge.hpp"

#include "obms/net/foxglove_ops.hpp"
#include "obms/net/web/monitor_page.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <deque>
#include <random>

#include <time.h>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace obms {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using proto::Json;
using foxglove::Channel;

namespace {

constexpr const char* kSubprotocol = "foxglove.websocket.v1";
constexpr std::uint8_t kMessageDataOpcode = 1;  // server binary opcode: message data
constexpr std::size_t kExtraControlMessages = 64;  // status/advertise lines queued beyond the data bound
// Connections beyond [foxglove] max_clients WebSocket clients that may still
// be served the page (GET /): a full set of watchers never hides it.
constexpr std::size_t kPageSlots = 4;
// Statuses sent for one client operation; the rest are summed up in one.
constexpr std::size_t kStatusesPerOp = 8;
constexpr std::size_t kChannelSlots = 16;  // channel ids are small (foxglove_channels.hpp)

bool offers_subprotocol(const http::request<http::string_body>& req) {
  const auto header = req[http::field::sec_websocket_protocol];
  std::size_t pos = 0;
  const std::string_view list(header.data(), header.size());
  while (pos <= list.size()) {
    std::size_t comma = list.find(',', pos);
    if (comma == std::string_view::npos) comma = list.size();
    std::string_view item = list.substr(pos, comma - pos);
    while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
    while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
    if (item == kSubprotocol) return true;
    pos = comma + 1;
  }
  return false;
}

// CPU time of the calling thread [ms].
double thread_cpu_ms() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

// One WebSocket client: HTTP request first (an upgrade, or a plain GET),
// then the Foxglove operations. One write in flight, a bounded queue behind.
class FoxgloveBridge::Client : public std::enable_shared_from_this<FoxgloveBridge::Client> {
 public:
  Client(FoxgloveBridge& bridge, std::uint64_t id, tcp::socket socket)
      : bridge_(bridge), id_(id), ws_(std::move(socket)) {
    boost::system::error_code ec;
    auto& sock = beast::get_lowest_layer(ws_).socket();
    if (bridge_.config_.send_buffer_bytes > 0)
      sock.set_option(asio::socket_base::send_buffer_size(static_cast<int>(bridge_.config_.send_buffer_bytes)), ec);
    sock.set_option(tcp::no_delay(true), ec);
    const auto ep = sock.remote_endpoint(ec);
    peer_ = ec ? std::string("?") : ep.address().to_string() + ":" + std::to_string(ep.port());
  }

  void start() {
    parser_.emplace();
    parser_->body_limit(4096);  // a WebSocket upgrade or a GET has no body to speak of
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(10));
    http::async_read(beast::get_lowest_layer(ws_), buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_request(ec); });
  }

  [[nodiscard]] bool ready() const noexcept { return ready_ && !closing_; }
  [[nodiscard]] std::uint64_t id() const noexcept { return id_; }
  /// Upgraded to a WebSocket (it holds one of the max_clients slots).
  [[nodiscard]] bool upgraded() const noexcept { return upgraded_; }

  /// True when some subscription of this client is on `channel`.
  [[nodiscard]] bool subscribes(Channel channel) const noexcept {
    const auto slot = static_cast<std::size_t>(channel);
    return slot < kChannelSlots && !by_channel_[slot].empty();
  }
  /// Subscriptions of this client on `channel`.
  [[nodiscard]] std::size_t subscriptions_on(Channel channel) const noexcept {
    const auto slot = static_cast<std::size_t>(channel);
    return slot < kChannelSlots ? by_channel_[slot].size() : 0;
  }

  /// A new tick: this client's per-tick allowance starts afresh.
  void begin_tick() noexcept {
    tick_messages_ = 0;
    tick_bytes_ = 0;
  }

  /// A message of `channel`: one binary frame per subscription on it (the
  /// payload is shared, each frame has its own 13-byte header), within this
  /// client's per-tick allowance of messages and bytes.
  /// `per_tick` false: outside the per-tick allowance (camera frames, which
  /// come at their own rate, not with ticks).
  void send_data(Channel channel, const std::shared_ptr<const std::string>& payload, std::uint64_t t_ns,
                 bool per_tick = true) {
    const auto slot = static_cast<std::size_t>(channel);
    if (slot >= kChannelSlots) return;
    for (const std::uint32_t sub : by_channel_[slot]) {
      if (per_tick && (tick_messages_ >= bridge_.config_.tick_messages_per_client ||
                       tick_bytes_ + payload->size() > bridge_.config_.tick_bytes_per_client)) {
        ++dropped_;
        ++limited_;
        if (!limit_told_) {
          limit_told_ = true;
          send_text(foxglove::status_text(
              {1, "message data limited: at most " + std::to_string(bridge_.config_.tick_messages_per_client) +
                      " messages and " + std::to_string(bridge_.config_.tick_bytes_per_client) +
                      " bytes per tick per connection ([foxglove] tick_messages_per_client, tick_bytes_per_client); "
                      "the rest of a tick's data for this connection is dropped"}));
        }
        continue;
      }
      if (per_tick) {
        ++tick_messages_;
        tick_bytes_ += payload->size();
      }
      Out out;
      out.data = payload;
      out.binary = true;
      out.droppable = true;
      out.has_header = true;
      char* p = out.header.data();
      p[0] = static_cast<char>(kMessageDataOpcode);
      for (int i = 0; i < 4; ++i) p[1 + i] = static_cast<char>((sub >> (8 * i)) & 0xffu);
      for (int i = 0; i < 8; ++i) p[5 + i] = static_cast<char>((t_ns >> (8 * i)) & 0xffu);
      enqueue(std::move(out));
    }
  }

  /// Data this client missed because the bridge's time for a tick ran out
  /// before its turn (counted with the queue's losses).
  void missed_tick() noexcept { ++dropped_; }

  void send_text(std::string text) {
    Out out;
    out.data = std::make_shared<const std::string>(std::move(text));
    enqueue(std::move(out));
  }

  /// The socket closed outright (a client that did not answer the close).
  void abort() {
    closing_ = true;
    finished_ = true;
    boost::system::error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

  /// Going away (1001) after what is queued.
  void close() {
    if (closing_) return;
    closing_ = true;
    if (!ready_) {
      boost::system::error_code ec;
      beast::get_lowest_layer(ws_).socket().close(ec);
      return;
    }
    if (writing_) {
      close_after_write_ = true;  // Beast allows one write (a close is one) at a time
    } else {
      send_close();
    }
  }

 private:
  struct Out {
    std::shared_ptr<const std::string> data;
    std::array<char, 13> header{};  // message data: opcode, subscription id, log time (before data)
    bool has_header = false;
    bool binary = false;
    bool droppable = false;  // message data: the oldest is lost when the queue is full
  };

  void send_close() {
    ws_.async_close(websocket::close_code::going_away,
                    [self = shared_from_this()](beast::error_code) { self->finish(); });
  }

  void on_request(beast::error_code ec) {
    if (ec) return finish();
    auto req = parser_->release();
    if (!websocket::is_upgrade(req)) return answer_http(req);
    if (!offers_subprotocol(req)) {
      return respond(http::status::bad_request, "text/plain",
                     "obms Foxglove bridge: the WebSocket subprotocol foxglove.websocket.v1 is required\n",
                     req.version());
    }
    if (bridge_.upgraded_count() >= bridge_.config_.max_clients) {
      bridge_.log_refusal();
      return respond(http::status::service_unavailable, "text/plain",
                     "obms Foxglove bridge: all " + std::to_string(bridge_.config_.max_clients) +
                         " WebSocket slots are in use ([foxglove] max_clients)\n",
                     req.version());
    }
    upgraded_ = true;
    beast::get_lowest_layer(ws_).expires_never();
    // A client that answers no ping for idle_timeout_s (one that neither
    // reads nor writes) is closed: silent sockets do not keep their slots.
    websocket::stream_base::timeout timeouts{};
    timeouts.handshake_timeout = std::chrono::seconds(10);
    timeouts.idle_timeout = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(bridge_.config_.idle_timeout_s));
    timeouts.keep_alive_pings = true;
    ws_.set_option(timeouts);
    ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
      res.set(http::field::sec_websocket_protocol, kSubprotocol);
      res.set(http::field::server, "obms");
    }));
    ws_.read_message_max(bridge_.config_.max_message_bytes);
    ws_.binary(true);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code e) { self->on_accept(e); });
  }

  void answer_http(const http::request<http::string_body>& req) {
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      return respond(http::status::method_not_allowed, "text/plain", "only GET\n", req.version());
    }
    if (req.target() == "/" || req.target() == "/index.html") {
      return respond(http::status::ok, "text/html; charset=utf-8", kMonitorPage, req.version());
    }
    respond(http::status::not_found, "text/plain",
            "not found: the monitor page is at /, and Foxglove connects to ws://HOST:PORT/ (foxglove.websocket.v1)\n",
            req.version());
  }

  void respond(http::status status, const char* type, std::string body, unsigned version) {
    auto res = std::make_shared<http::response<http::string_body>>(status, version);
    res->set(http::field::server, "obms");
    res->set(http::field::content_type, type);
    res->keep_alive(false);
    res->body() = std::move(body);
    res->prepare_payload();
    http::async_write(beast::get_lowest_layer(ws_), *res, [self = shared_from_this(), res](beast::error_code, std::size_t) {
      boost::system::error_code ec;
      beast::get_lowest_layer(self->ws_).socket().shutdown(tcp::socket::shutdown_send, ec);
      self->finish();
    });
  }

  void on_accept(beast::error_code ec) {
    if (ec) return finish();
    ready_ = true;
    spdlog::info("foxglove client {} ({}) connected", id_, peer_);
    send_text(bridge_.server_info_text());
    send_text(bridge_.advertise_text());
    read();
  }

  void read() {
    ws_.async_read(rbuf_, [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
  }

  void on_read(beast::error_code ec) {
    if (ec) {
      if (ec == websocket::error::message_too_big) {
        spdlog::warn("foxglove client {} ({}): a message over {} bytes, closed (1009)", id_, peer_,
                     bridge_.config_.max_message_bytes);
      } else if (ec == beast::error::timeout) {
        spdlog::info("foxglove client {} ({}): no answer to a ping for {} s ([foxglove] idle_timeout_s), closed", id_,
                     peer_, bridge_.config_.idle_timeout_s);
      }
      return finish();
    }
    const bool binary = ws_.got_binary();
    const std::string text = beast::buffers_to_string(rbuf_.data());
    rbuf_.consume(rbuf_.size());
    if (binary) {
      send_text(foxglove::status_text(foxglove::binary_frame_status()));
    } else {
      handle(text);
    }
    if (!closing_) read();
  }

  void handle(const std::string& text) {
    const foxglove::ClientOp op = foxglove::parse_client_text(text, bridge_.channels_, bool(bridge_.estop_));
    std::vector<foxglove::StatusReply> statuses = op.statuses;
    if (op.estop) {
      spdlog::warn("foxglove client {} ({}): e-stop requested from the web monitor", id_, peer_);
      bridge_.estop_();
      statuses.push_back({0, "obms.estop: sent (the mode event on /obms/log and telemetry show the stop)"});
    }
    const std::size_t per_op = bridge_.config_.max_subscriptions_per_op;
    const std::size_t per_client = bridge_.config_.max_subscriptions;
    if (op.subscribe.size() > per_op) {
      // Refused whole: a client finds out at once, not after half of it.
      statuses.push_back({2, "subscribe: too many subscriptions in one operation: at most " + std::to_string(per_op) +
                                 " ([foxglove] max_subscriptions_per_op), got " + std::to_string(op.subscribe.size()) +
                                 "; none taken"});
    } else {
      std::size_t refused = 0;
      for (const auto& [sub, channel] : op.subscribe) {
        if (subscriptions_.count(sub) != 0) {
          statuses.push_back({2, "subscribe: subscription id " + std::to_string(sub) + " is in use"});
          continue;
        }
        if (subscriptions_.size() >= per_client) {
          ++refused;
          continue;
        }
        subscriptions_.emplace(sub, channel);
        const auto slot = static_cast<std::size_t>(channel);
        if (slot < kChannelSlots) by_channel_[slot].push_back(sub);
        if (channel == Channel::scene) bridge_.last_world_t_ = -1e9;  // the world goes out on the next tick
      }
      if (refused > 0) {
        statuses.push_back({2, "subscribe: too many subscriptions: at most " + std::to_string(per_client) +
                                   " per connection ([foxglove] max_subscriptions); " + std::to_string(refused) +
                                   " of this operation refused"});
      }
    }
    for (const auto sub : op.unsubscribe) {
      const auto it = subscriptions_.find(sub);
      if (it == subscriptions_.end()) {
        statuses.push_back({1, "unsubscribe: no subscription " + std::to_string(sub)});
        continue;
      }
      const auto slot = static_cast<std::size_t>(it->second);
      if (slot < kChannelSlots) std::erase(by_channel_[slot], sub);
      subscriptions_.erase(it);
    }
    if (!op.subscribe.empty() || !op.unsubscribe.empty()) bridge_.update_camera_demand();
    // One op of many bad entries gets a few statuses, not thousands.
    for (std::size_t i = 0; i < statuses.size() && i < kStatusesPerOp; ++i) send_text(foxglove::status_text(statuses[i]));
    if (statuses.size() > kStatusesPerOp) {
      send_text(foxglove::status_text(
          {2, "... and " + std::to_string(statuses.size() - kStatusesPerOp) + " more problems in this operation"}));
    }
  }

  void enqueue(Out out) {
    if (closing_ || !ready_) return;
    const std::size_t limit = bridge_.config_.queue_messages;
    if (out.droppable) {
      if (queued_data_ >= limit) {
        // The oldest queued data message goes (a slow client sees the
        // newest state, late; the control loop never waits).
        for (auto it = out_.begin(); it != out_.end(); ++it) {
          if (it->droppable) {
            out_.erase(it);
            --queued_data_;
            ++dropped_;
            break;
          }
        }
      }
      ++queued_data_;
    } else if (out_.size() >= limit + kExtraControlMessages) {
      spdlog::warn("foxglove client {} ({}) does not read: closed", id_, peer_);
      closing_ = true;
      boost::system::error_code ec;
      beast::get_lowest_layer(ws_).socket().close(ec);
      return;
    }
    out_.push_back(std::move(out));
    if (!writing_) write();
  }

  void write() {
    writing_ = true;
    // The message being written leaves the queue: dropping the oldest never
    // touches the buffers of a write in flight.
    in_flight_ = std::move(out_.front());
    out_.pop_front();
    if (in_flight_.droppable) --queued_data_;
    ws_.binary(in_flight_.binary);
    auto done = [self = shared_from_this()](beast::error_code ec, std::size_t) {
      self->in_flight_ = Out{};
      if (ec) {
        self->writing_ = false;
        return self->finish();
      }
      if (self->close_after_write_) {
        // Going away after what is queued: the last events (the shutdown's
        // among them) reach the client before its close.
        if (!self->out_.empty()) return self->write();
        self->writing_ = false;
        self->close_after_write_ = false;
        return self->send_close();
      }
      if (self->out_.empty() || self->closing_) {
        self->writing_ = false;
        return;
      }
      self->write();
    };
    if (in_flight_.has_header) {
      const std::array<asio::const_buffer, 2> frame{asio::buffer(in_flight_.header), asio::buffer(*in_flight_.data)};
      ws_.async_write(frame, std::move(done));
    } else {
      ws_.async_write(asio::buffer(*in_flight_.data), std::move(done));
    }
  }

  void finish() {
    if (finished_) return;
    finished_ = true;
    closing_ = true;
    boost::system::error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
    if (ready_) {
      spdlog::info("foxglove client {} ({}) disconnected ({} messages dropped){}", id_, peer_, dropped_,
                   limited_ > 0 ? ", " + std::to_string(limited_) + " of them at the per-tick limit" : std::string());
    }
    bridge_.remove(id_);
  }

  FoxgloveBridge& bridge_;
  std::uint64_t id_;
  std::string peer_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  beast::flat_buffer rbuf_;
  std::map<std::uint32_t, Channel> subscriptions_;
  std::array<std::vector<std::uint32_t>, kChannelSlots> by_channel_;  ///< subscription ids per channel id
  std::deque<Out> out_;
  Out in_flight_;
  std::size_t queued_data_ = 0;  ///< droppable messages in out_
  std::size_t tick_messages_ = 0;
  std::size_t tick_bytes_ = 0;
  bool limit_told_ = false;
  std::uint64_t limited_ = 0;
  bool upgraded_ = false;
  bool writing_ = false;
  bool ready_ = false;
  bool closing_ = false;
  bool finished_ = false;
  bool close_after_write_ = false;
  std::uint64_t dropped_ = 0;
};

FoxgloveBridge::FoxgloveBridge(asio::io_context& io, const FoxgloveConfig& config, foxglove::BridgeFacts facts,
                               double tick_rate_hz)
    : io_(io),
      config_(config),
      facts_(std::move(facts)),
      channels_(foxglove::channels(facts_)),
      tick_rate_hz_(tick_rate_hz),
      acceptor_(io),
      accept_timer_(io) {
  std::random_device rd;
  session_id_ = std::to_string(rd()) + std::to_string(rd());
}

FoxgloveBridge::~FoxgloveBridge() = default;

common::Result<void> FoxgloveBridge::listen() {
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(config_.listen_host, ec);
  const std::string where = config_.listen_host + ":" + std::to_string(config_.listen_port);
  if (ec) return common::fail("bad_config", "foxglove.listen: bad address '" + where + "': " + ec.message());
  const tcp::endpoint ep(address, config_.listen_port);
  acceptor_.open(ep.protocol(), ec);
  if (!ec) acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) acceptor_.bind(ep, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) return common::fail("io", "foxglove bridge cannot listen on " + where + ": " + ec.message());
  const auto bound = acceptor_.local_endpoint(ec);
  port_ = ec ? 0 : bound.port();
  return {};
}

std::uint16_t FoxgloveBridge::port() const { return port_; }

void FoxgloveBridge::start() {
  spdlog::info("foxglove bridge on ws://{}:{} (monitor-only)", config_.listen_host, port());
  accept();
}

void FoxgloveBridge::accept() {
  acceptor_.async_accept([this](boost::system::error_code ec, tcp::socket socket) {
    if (stopped_ || ec == asio::error::operation_aborted) return;
    if (ec) {
      // Out of descriptors (EMFILE, ENFILE) or buffers: accepting again at
      // once would fail again at once and spin. Wait a little, log rarely.
      ++accept_errors_;
      const auto now = std::chrono::steady_clock::now();
      if (now - last_accept_log_ >= std::chrono::seconds(10)) {
        spdlog::warn("foxglove bridge: accept failed: {} ({} failures since the last report); retrying in 100 ms",
                     ec.message(), accept_errors_);
        accept_errors_ = 0;
        last_accept_log_ = now;
      }
      accept_timer_.expires_after(std::chrono::milliseconds(100));
      accept_timer_.async_wait([this](const boost::system::error_code& e) {
        if (!e && !stopped_) accept();
      });
      return;
    }
    if (clients_.size() >= config_.max_clients + kPageSlots) {
      log_refusal();
      boost::system::error_code e;
      socket.close(e);
    } else {
      // Beyond max_clients WebSocket clients a connection may still get the
      // page; its upgrade is refused (503) in Client::on_request.
      auto c = std::make_shared<Client>(*this, next_id_++, std::move(socket));
      clients_[next_id_ - 1] = c;
      c->start();
    }
    accept();
  });
}

std::size_t FoxgloveBridge::upgraded_count() const noexcept {
  std::size_t n = 0;
  for (const auto& [id, c] : clients_) n += c->upgraded() ? 1 : 0;
  return n;
}

void FoxgloveBridge::log_refusal() {
  ++refusals_;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_refusal_log_ < std::chrono::seconds(10)) return;
  spdlog::warn("foxglove bridge: {} WebSocket clients ([foxglove] max_clients), {} connection(s) refused since the last "
               "report", upgraded_count(), refusals_);
  refusals_ = 0;
  last_refusal_log_ = now;
}

void FoxgloveBridge::stop(std::function<void()> done, std::chrono::milliseconds grace) {
  stopped_ = true;
  boost::system::error_code ec;
  acceptor_.close(ec);
  accept_timer_.cancel();
  std::vector<std::shared_ptr<Client>> all;
  for (auto& [id, c] : clients_) all.push_back(c);
  for (auto& c : all) c->close();
  if (clients_.empty() || !done) {
    if (done) done();
    return;
  }
  stopped_done_ = std::move(done);
  stop_timer_ = std::make_unique<asio::steady_timer>(io_, grace);
  stop_timer_->async_wait([this](const boost::system::error_code& e) {
    if (e) return;
    std::vector<std::shared_ptr<Client>> rest;
    for (auto& [id, c] : clients_) rest.push_back(c);
    for (auto& c : rest) c->abort();  // no close reply in time: the socket goes
    clients_.clear();
    if (auto d = std::move(stopped_done_)) d();
  });
}

void FoxgloveBridge::remove(std::uint64_t id) {
  // The client may be running the caller: keep it alive until it returns.
  const auto it = clients_.find(id);
  if (it == clients_.end()) return;
  auto keep = it->second;
  clients_.erase(it);
  update_camera_demand();
  asio::post(io_, [keep] {});
  if (stopped_ && clients_.empty() && stopped_done_) {
    if (stop_timer_) stop_timer_->cancel();
    auto d = std::move(stopped_done_);
    stopped_done_ = nullptr;
    d();
  }
}

std::size_t FoxgloveBridge::client_count() const noexcept {
  std::size_t n = 0;
  for (const auto& [id, c] : clients_) n += c->ready() ? 1 : 0;
  return n;
}

std::string FoxgloveBridge::server_info_text() const {
  Json meta{{"robot_body_radius_m", std::to_string(facts_.robot.body_radius_m)},
            {"sonars", std::to_string(facts_.robot.sonars.size())}};
  if (facts_.world) meta["world"] = facts_.world->name;
  if (estop_) meta["obms.estop"] = "offered";
  return Json{{"op", "serverInfo"},
              {"name", "obms"},
              {"capabilities", Json::array()},
              {"supportedEncodings", Json::array({"json"})},
              {"metadata", std::move(meta)},
              {"sessionId", session_id_}}
      .dump();
}

std::string FoxgloveBridge::advertise_text() const {
  Json list = Json::array();
  for (const auto& c : channels_) {
    list.push_back(Json{{"id", static_cast<std::uint32_t>(c.id)},
                        {"topic", c.topic},
                        {"encoding", "json"},
                        {"schemaName", c.schema_name},
                        {"schema", c.schema},
                        {"schemaEncoding", "jsonschema"}});
  }
  return Json{{"op", "advertise"}, {"channels", std::move(list)}}.dump();
}

void FoxgloveBridge::publish(Channel channel, const Json& message, double t_s) {
  if (message.is_null()) return;
  std::shared_ptr<const std::string> payload;
  for (auto& [id, c] : clients_) {
    if (!c->ready() || !c->subscribes(channel)) continue;
    if (!payload) payload = std::make_shared<const std::string>(message.dump());  // encoded once
    c->send_data(channel, payload, foxglove::log_time_ns(t_s, facts_));
  }
}

void FoxgloveBridge::on_tick(const proto::Telemetry& t) {
  last_t_s_ = t.t_s;
  if (clients_.empty()) return;
  for (auto& [id, c] : clients_) c->begin_tick();
  // Each wanted channel's message is encoded once for everyone.
  const double tick_period = tick_rate_hz_ > 0.0 ? 1.0 / tick_rate_hz_ : 0.0;
  std::vector<std::pair<Channel, std::shared_ptr<const std::string>>> messages;
  for (const auto& spec : channels_) {
    // Events and camera frames are published as they come, not per tick.
    if (spec.id == Channel::log || spec.id == Channel::camera || spec.id == Channel::camera_calibration) continue;
    bool wanted = false;
    for (auto& [id, c] : clients_) wanted = wanted || (c->ready() && c->subscribes(spec.id));
    if (!wanted) continue;
    if (config_.rate_hz > 0.0) {
      auto& decimator = decimators_.try_emplace(spec.id, config_.rate_hz, tick_period).first->second;
      if (!decimator.take(t.t_s)) continue;
    }
    bool with_world = false;
    if (spec.id == Channel::scene && t.t_s - last_world_t_ >= 1.0) {
      with_world = true;
      last_world_t_ = t.t_s;
    }
    const Json m = foxglove::tick_message(spec.id, t, facts_, with_world);
    if (!m.is_null()) messages.emplace_back(spec.id, std::make_shared<const std::string>(m.dump()));
  }
  if (messages.empty()) return;
  // Client by client, starting after the last one served, until the tick's
  // time budget is spent; whoever is left misses this tick and is first on
  // the next one (every client gets its turn, none can take all the time).
  const std::uint64_t t_ns = foxglove::log_time_ns(t.t_s, facts_);
  // The bridge's own CPU time, not wall time: a thread preempted by others
  // on a busy machine has not spent the budget.
  const double start_ms = thread_cpu_ms();
  const double budget_ms = config_.tick_budget_ms;
  std::vector<std::shared_ptr<Client>> order;
  order.reserve(clients_.size());
  for (auto it = clients_.upper_bound(fanout_cursor_); it != clients_.end(); ++it) order.push_back(it->second);
  for (auto it = clients_.begin(); it != clients_.end() && it->first <= fanout_cursor_; ++it) order.push_back(it->second);
  std::size_t served = 0;
  for (const auto& c : order) {
    if (served > 0 && thread_cpu_ms() - start_ms > budget_ms) break;
    ++served;
    fanout_cursor_ = c->id();
    if (!c->ready()) continue;
    for (const auto& [channel, payload] : messages)
      if (c->subscribes(channel)) c->send_data(channel, payload, t_ns);
  }
  if (served < order.size()) {
    ++budget_exhausted_;
    for (std::size_t i = served; i < order.size(); ++i) order[i]->missed_tick();
    const auto now = std::chrono::steady_clock::now();
    if (now - last_budget_log_ >= std::chrono::seconds(10)) {
      spdlog::warn("foxglove bridge: a tick's fan-out took over {} ms of CPU ([foxglove] tick_budget_ms): {} of {} clients "
                   "wait for the next tick ({} such ticks since the last report)",
                   config_.tick_budget_ms, order.size() - served, order.size(), budget_exhausted_);
      budget_exhausted_ = 0;
      last_budget_log_ = now;
    }
  }
}

void FoxgloveBridge::update_camera_demand() {
  std::size_t n = 0;
  for (const auto& [id, c] : clients_) n += c->subscriptions_on(Channel::camera);
  if (n == camera_viewers_) return;
  camera_viewers_ = n;
  if (camera_demand_) camera_demand_(n);
}

void FoxgloveBridge::on_camera_frame(double t_s, const std::string& jpeg) {
  if (!facts_.camera) return;
  const std::uint64_t t_ns = foxglove::log_time_ns(t_s, facts_);
  std::shared_ptr<const std::string> image, calibration;
  for (auto& [id, c] : clients_) {
    if (!c->ready()) continue;
    if (c->subscribes(Channel::camera)) {
      if (!image) image = std::make_shared<const std::string>(foxglove::camera_message(t_s, jpeg, facts_.unix_ns_at_zero).dump());
      c->send_data(Channel::camera, image, t_ns, false);
    }
    if (c->subscribes(Channel::camera_calibration)) {
      if (!calibration) {
        calibration = std::make_shared<const std::string>(foxglove::calibration_message(t_s, *facts_.camera, facts_.unix_ns_at_zero).dump());
      }
      c->send_data(Channel::camera_calibration, calibration, t_ns, false);
    }
  }
}

void FoxgloveBridge::on_event(const Json& event) {
  publish(Channel::log, foxglove::log_message(event, last_t_s_, facts_.unix_ns_at_zero), last_t_s_);
}

}  // namespace obms
