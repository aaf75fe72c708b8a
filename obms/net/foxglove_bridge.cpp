// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio
// scheduler once it is inlined here (as in obms/daemon.cpp).
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include "obms/net/foxglove_bridge.hpp"

#include "obms/net/foxglove_ops.hpp"
#include "obms/net/web/monitor_page.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstring>
#include <deque>
#include <random>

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

  /// True when some subscription of this client is on `channel`.
  [[nodiscard]] bool subscribes(Channel channel) const noexcept {
    for (const auto& [sub, ch] : subscriptions_)
      if (ch == channel) return true;
    return false;
  }

  /// A message of `channel`: one binary frame per subscription on it.
  void send_data(Channel channel, const std::string& payload, std::uint64_t t_ns) {
    for (const auto& [sub, ch] : subscriptions_) {
      if (ch != channel) continue;
      auto frame = std::make_shared<std::string>(13 + payload.size(), '\0');
      char* p = frame->data();
      p[0] = static_cast<char>(kMessageDataOpcode);
      for (int i = 0; i < 4; ++i) p[1 + i] = static_cast<char>((sub >> (8 * i)) & 0xffu);
      for (int i = 0; i < 8; ++i) p[5 + i] = static_cast<char>((t_ns >> (8 * i)) & 0xffu);
      std::memcpy(p + 13, payload.data(), payload.size());
      enqueue(Out{std::move(frame), true, true});
    }
  }

  void send_text(std::string text) { enqueue(Out{std::make_shared<const std::string>(std::move(text)), false, false}); }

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
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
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
    const foxglove::ClientOp op = foxglove::parse_client_text(text, bridge_.channels_);
    for (const auto& st : op.statuses) send_text(foxglove::status_text(st));
    for (const auto& [sub, channel] : op.subscribe) {
      if (!subscriptions_.emplace(sub, channel).second) {
        send_text(foxglove::status_text({2, "subscribe: subscription id " + std::to_string(sub) + " is in use"}));
        continue;
      }
      if (channel == Channel::scene) bridge_.last_world_t_ = -1e9;  // the world goes out on the next tick
    }
    for (const auto sub : op.unsubscribe) {
      if (subscriptions_.erase(sub) == 0)
        send_text(foxglove::status_text({1, "unsubscribe: no subscription " + std::to_string(sub)}));
    }
  }

  void enqueue(Out out) {
    if (closing_ || !ready_) return;
    const std::size_t limit = bridge_.config_.queue_messages;
    if (out.droppable) {
      std::size_t data = 0;
      for (const auto& o : out_) data += o.droppable ? 1 : 0;
      if (data >= limit) {
        // The oldest data message not being written goes (a slow client
        // sees the newest state, late; the control loop never waits).
        for (auto it = out_.begin() + (writing_ ? 1 : 0); it != out_.end(); ++it) {
          if (it->droppable) {
            out_.erase(it);
            ++dropped_;
            break;
          }
        }
      }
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
    const Out& front = out_.front();
    ws_.binary(front.binary);
    ws_.async_write(asio::buffer(*front.data), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      self->out_.pop_front();
      if (ec) {
        self->writing_ = false;
        return self->finish();
      }
      if (self->close_after_write_) {
        self->writing_ = false;
        self->close_after_write_ = false;
        return self->send_close();
      }
      if (self->out_.empty() || self->closing_) {
        self->writing_ = false;
        return;
      }
      self->write();
    });
  }

  void finish() {
    if (finished_) return;
    finished_ = true;
    closing_ = true;
    boost::system::error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
    if (ready_) spdlog::info("foxglove client {} ({}) disconnected ({} messages dropped)", id_, peer_, dropped_);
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
  std::deque<Out> out_;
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
      acceptor_(io) {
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
  return {};
}

std::uint16_t FoxgloveBridge::port() const {
  boost::system::error_code ec;
  const auto ep = acceptor_.local_endpoint(ec);
  return ec ? 0 : ep.port();
}

void FoxgloveBridge::start() {
  spdlog::info("foxglove bridge on ws://{}:{} (monitor-only)", config_.listen_host, port());
  accept();
}

void FoxgloveBridge::accept() {
  acceptor_.async_accept([this](boost::system::error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec != asio::error::operation_aborted && !stopped_) accept();
      return;
    }
    if (stopped_) return;
    if (clients_.size() >= config_.max_clients) {
      spdlog::warn("foxglove bridge: {} clients already, a new connection is refused", clients_.size());
      boost::system::error_code e;
      socket.close(e);
    } else {
      auto c = std::make_shared<Client>(*this, next_id_++, std::move(socket));
      clients_[next_id_ - 1] = c;
      c->start();
    }
    accept();
  });
}

void FoxgloveBridge::stop(std::function<void()> done, std::chrono::milliseconds grace) {
  stopped_ = true;
  boost::system::error_code ec;
  acceptor_.close(ec);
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
  std::string payload;
  for (auto& [id, c] : clients_) {
    if (!c->ready() || !c->subscribes(channel)) continue;
    if (payload.empty()) payload = message.dump();  // encoded once, for the first subscriber
    c->send_data(channel, payload, foxglove::to_ns(t_s));
  }
}

void FoxgloveBridge::on_tick(const proto::Telemetry& t) {
  last_t_s_ = t.t_s;
  if (clients_.empty()) return;
  const double tick_period = tick_rate_hz_ > 0.0 ? 1.0 / tick_rate_hz_ : 0.0;
  for (const auto& spec : channels_) {
    if (spec.id == Channel::log) continue;
    bool wanted = false;
    for (auto& [id, c] : clients_) wanted = wanted || (c->ready() && c->subscribes(spec.id));
    if (!wanted) continue;
    if (config_.rate_hz > 0.0) {
      auto& last = last_sent_t_[spec.id];
      if (t.t_s - last < 1.0 / config_.rate_hz - 0.5 * tick_period) continue;
      last = t.t_s;
    }
    bool with_world = false;
    if (spec.id == Channel::scene && t.t_s - last_world_t_ >= 1.0) {
      with_world = true;
      last_world_t_ = t.t_s;
    }
    publish(spec.id, foxglove::tick_message(spec.id, t, facts_, with_world), t.t_s);
  }
}

void FoxgloveBridge::on_event(const Json& event) {
  publish(Channel::log, foxglove::log_message(event, last_t_s_), last_t_s_);
}

}  // namespace obms
