#include "proto/client.hpp"

#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fcntl.h>

#include "proto/auth.hpp"

namespace proto {

namespace {

using Clock = std::chrono::steady_clock;

common::Error err(std::string_view code_name, std::string message) {
  return common::fail(std::string(code_name), std::move(message));
}

// Pops entries of `queue` (guarded by `lock`) until one is `wanted`; waits on
// `cv` for more until `deadline`, and gives up once the link is down and the
// queue is drained. Shared by the telemetry and event waits.
template <class T, class Wanted>
std::optional<T> pop_wanted(std::unique_lock<std::mutex>& lock, std::condition_variable& cv, std::deque<T>& queue,
                            const bool& connected, Clock::time_point deadline, Wanted wanted) {
  for (;;) {
    while (!queue.empty()) {
      T item = std::move(queue.front());
      queue.pop_front();
      if (wanted(item)) return item;
    }
    if (!connected) return std::nullopt;
    if (cv.wait_until(lock, deadline) == std::cv_status::timeout && queue.empty()) return std::nullopt;
  }
}

int remaining_ms(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left < 0 ? 0 : static_cast<int>(left);
}

// The error of an `error` line as common::Error. Read field by field rather
// than with error_reply_from_json: a code newer than this library must still
// reach the caller as sent, not as a decoding failure.
common::Error server_error(const Json& j) {
  const Json& e = j.contains("error") && j["error"].is_object() ? j["error"] : Json::object();
  std::string c = e.contains("code") && e["code"].is_string() ? e["code"].get<std::string>() : std::string(code::internal);
  std::string m = e.contains("message") && e["message"].is_string() ? e["message"].get<std::string>() : "error without message";
  return common::fail(std::move(c), std::move(m));
}

}  // namespace

Client::Client(ClientOptions options) : options_(std::move(options)), inbox_(options_.max_line_bytes) {}

Client::~Client() { close(); }  // fd_ closes itself after the reader has joined

common::Result<std::unique_ptr<Client>> Client::connect(ClientOptions options) {
  std::unique_ptr<Client> c(new Client(std::move(options)));
  if (auto r = c->open(); !r) return std::move(r).error();
  if (auto r = c->handshake(); !r) return std::move(r).error();
  {
    std::lock_guard lock(c->mutex_);
    c->connected_ = true;
  }
  c->reader_ = std::thread([raw = c.get()] { raw->reader_loop(); });
  // A third of the server's silence timeout leaves two heartbeats of margin.
  auto every = c->options_.heartbeat;
  if (const auto& t = c->welcome_.holder_silence_timeout_s; t && *t > 0.0) {
    every = std::min(every, std::chrono::milliseconds(static_cast<std::int64_t>(*t * 1000.0 / 3.0)));
  }
  if (every > std::chrono::milliseconds::zero()) {
    c->heartbeat_ = std::thread([raw = c.get(), every] { raw->heartbeat_loop(every); });
  }
  return c;
}

common::Result<void> Client::open() {
  const std::string where = options_.host + ":" + std::to_string(options_.port);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  const std::string port = std::to_string(options_.port);
  if (const int rc = ::getaddrinfo(options_.host.c_str(), port.c_str(), &hints, &found); rc != 0) {
    return err(code::connect_failed, "cannot resolve " + where + ": " + ::gai_strerror(rc));
  }
  std::unique_ptr<addrinfo, decltype(&::freeaddrinfo)> list(found, &::freeaddrinfo);
  std::string last_error = "no address";
  const auto deadline = Clock::now() + options_.timeout;
  for (addrinfo* a = list.get(); a != nullptr; a = a->ai_next) {
    common::UniqueFd sock(::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, a->ai_protocol));
    const int fd = sock.get();
    if (!sock.valid()) {
      last_error = std::strerror(errno);
      continue;
    }
    int rc = ::connect(fd, a->ai_addr, a->ai_addrlen);
    if (rc != 0 && errno == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      rc = ::poll(&p, 1, remaining_ms(deadline));
      if (rc == 1) {
        int so_error = 0;
        socklen_t len = sizeof so_error;
        ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &so_error, &len);
        rc = so_error == 0 ? 0 : -1;
        errno = so_error;
      } else {
        rc = -1;
        errno = ETIMEDOUT;
      }
    }
    if (rc == 0) {
      // Back to blocking: the reader thread blocks in recv().
      ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      fd_ = std::move(sock);
      return {};
    }
    last_error = std::strerror(errno);
  }
  return err(code::connect_failed, "cannot connect to obms at " + where + ": " + last_error);
}

common::Result<void> Client::write_line(const std::string& line) {
  std::lock_guard lock(write_mutex_);
  return send_locked(line);
}

common::Result<void> Client::send_locked(const std::string& line) {
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::send(fd_.get(), line.data() + done, line.size() - done, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      return err(code::disconnected, std::string("cannot send to obms: ") + std::strerror(errno));
    }
    done += static_cast<std::size_t>(n);
  }
  last_write_ms_.store(sent_ms());
  return {};
}

common::Result<Json> Client::read_handshake_line(Clock::time_point deadline) {
  char buf[4096];
  for (;;) {
    if (auto line = inbox_.next_line()) {
      auto m = decode(*line);
      if (!m) {
        // Quoted (shortened and escaped by whoever prints it) so the user sees what answered.
        const std::string start(line->substr(0, 40));
        return err(code::bad_message, "it sent '" + start + (line->size() > 40 ? "...'" : "'") +
                                          " where a JSON line was expected: " + m.error().message);
      }
      return std::move(m->body);
    }
    if (inbox_.overflowed()) return err(code::line_too_long, "it sent a line longer than the limit");
    pollfd p{fd_.get(), POLLIN, 0};
    const int rc = ::poll(&p, 1, remaining_ms(deadline));
    if (rc == 0) return err(code::timeout, "no answer from obms during the handshake");
    if (rc < 0 && errno == EINTR) continue;
    const ssize_t n = ::recv(fd_.get(), buf, sizeof buf, 0);
    if (n == 0) return err(code::disconnected, "it closed the connection before welcome");
    if (n < 0) {
      if (errno == EINTR) continue;
      return err(code::disconnected, std::string("cannot read from obms: ") + std::strerror(errno));
    }
    inbox_.feed(std::string_view(buf, static_cast<std::size_t>(n)));
  }
}

common::Result<void> Client::handshake() {
  auto r = exchange_hello();
  if (r) return r;
  // Until welcome, anything but the protocol's own lines means the peer is
  // something else (a web server, another service, a port that just
  // closes): say so, instead of reporting a lost link.
  const std::string_view c = r.error().code;
  if (c == code::disconnected || c == code::bad_message || c == code::line_too_long) {
    return err(code::not_obms, "the peer at " + options_.host + ":" + std::to_string(options_.port) +
                                   " does not speak the obms protocol (" + r.error().message + ")");
  }
  return r;
}

common::Result<void> Client::exchange_hello() {
  const auto deadline = Clock::now() + options_.timeout;
  Json hello{{"type", "hello"}, {"version", kVersion}, {"role", to_string(options_.role)}, {"name", options_.name}};
  if (options_.takeover) hello["takeover"] = true;
  if (auto r = write_line(encode(hello)); !r) return r;
  for (;;) {
    auto j = read_handshake_line(deadline);
    if (!j) return std::move(j).error();
    const std::string type = (*j)["type"].get<std::string>();
    if (type == "error") return server_error(*j);
    if (type == "challenge") {
      auto challenge = challenge_from_json(*j);
      if (!challenge) return err(code::bad_message, "its challenge is malformed: " + challenge.error().message);
      if (options_.token.empty()) {
        return err(code::auth_failed, std::string("obms asks for a token for role ") +
                                          std::string(to_string(options_.role)) + " and none was given");
      }
      const Json auth{{"type", "auth"},
                      {"hmac", auth_response(options_.token, options_.role, challenge->nonce)}};
      if (auto r = write_line(encode(auth)); !r) return r;
      continue;
    }
    if (type == "welcome") {
      auto w = welcome_from_json(*j);
      // A welcome that fails to decode keeps its field error (missing_field,
      // bad_field naming welcome.<field>): that is an obms of another
      // version, not a stranger.
      if (!w) return std::move(w).error();
      welcome_ = std::move(*w);
      return {};
    }
    // Events (e.g. lease) may not precede welcome; anything else is a protocol error.
    return err(code::bad_message, "it sent '" + type + "' before welcome");
  }
}

void Client::reader_loop() {
  char buf[16384];
  // Lines that arrived together with the welcome.
  while (auto line = inbox_.next_line()) {
    auto m = decode(*line);
    if (m) dispatch(std::move(*m));
  }
  for (;;) {
    const ssize_t n = ::recv(fd_.get(), buf, sizeof buf, 0);
    if (n == 0) {
      mark_disconnected(err(code::disconnected, "obms closed the connection"));
      return;
    }
    if (n < 0) {
      if (errno == EINTR) continue;
      mark_disconnected(err(code::disconnected, std::string("connection to obms lost: ") + std::strerror(errno)));
      return;
    }
    inbox_.feed(std::string_view(buf, static_cast<std::size_t>(n)));
    while (auto line = inbox_.next_line()) {
      auto m = decode(*line);
      if (m) dispatch(std::move(*m));
    }
    if (inbox_.overflowed()) {
      mark_disconnected(err(code::line_too_long, "obms sent a line longer than the limit"));
      return;
    }
  }
}

void Client::dispatch(Message message) {
  if (message.type == "telemetry") {
    auto t = telemetry_from_json(message.body);
    if (!t) {
      // Not delivered (a half-decoded tick would mislead the caller), but
      // counted and kept, so a server/library mismatch is visible.
      std::lock_guard lock(mutex_);
      ++telemetry_rejected_;
      last_telemetry_error_ = std::move(t).error();
      return;
    }
    std::function<void(const Telemetry&)> cb;
    {
      std::lock_guard lock(mutex_);
      cb = telemetry_callback_;
      if (!cb) {
        if (telemetry_.size() >= options_.telemetry_queue_max && !telemetry_.empty()) {
          telemetry_.pop_front();
          ++telemetry_lost_;
        }
        telemetry_.push_back(std::move(*t));
        cv_.notify_all();
        return;
      }
    }
    cb(*t);
    return;
  }
  std::lock_guard lock(mutex_);
  ++lines_seen_;
  if ((message.type == "reply" || message.type == "error") && message.id) {
    const auto it = pending_.find(*message.id);
    if (it != pending_.end()) {
      last_reply_seq_ = lines_seen_;
      it->second = std::move(message.body);
      cv_.notify_all();
      return;
    }
  }
  if (message.type == "event" || message.type == "error") {
    Event e;
    e.name = message.type == "error" ? "error"
             : message.body.contains("event") && message.body["event"].is_string()
                 ? message.body["event"].get<std::string>()
                 : "";
    if (message.type == "error") disconnect_reason_ = server_error(message.body);
    e.body = std::move(message.body);
    e.seq = lines_seen_;
    events_.push_back(std::move(e));
    cv_.notify_all();
  }
}

void Client::heartbeat_loop(std::chrono::milliseconds every) {
  std::unique_lock lock(mutex_);
  for (;;) {
    if (stopping_ || !connected_) return;
    const auto idle = std::chrono::milliseconds(static_cast<std::int64_t>(sent_ms() - last_write_ms_.load()));
    if (idle < every) {
      cv_.wait_for(lock, every - idle);
      continue;
    }
    lock.unlock();
    // Without id: a ping that succeeds gets no reply, so idle costs one short line.
    const bool sent = static_cast<bool>(send("ping", Json{{"sent_ms", sent_ms()}}));
    lock.lock();
    if (!sent) return;  // the link is gone; the reader reports it
  }
}

void Client::mark_disconnected(common::Error why) {
  std::lock_guard lock(mutex_);
  connected_ = false;
  if (!disconnect_reason_) disconnect_reason_ = std::move(why);
  cv_.notify_all();
}

common::Result<Json> Client::request(std::string_view type, Json fields) {
  return request(type, std::move(fields), options_.timeout);
}

common::Result<Json> Client::request(std::string_view type, Json fields, std::chrono::milliseconds timeout) {
  std::uint64_t id = 0;
  {
    std::lock_guard lock(mutex_);
    if (!connected_) return err(code::disconnected, "not connected to obms");
    id = next_id_++;
    pending_.emplace(id, std::nullopt);
  }
  Json j = fields.is_object() ? std::move(fields) : Json::object();
  j["type"] = type;
  j["id"] = id;
  if (auto r = write_line(encode(j)); !r) {
    std::lock_guard lock(mutex_);
    pending_.erase(id);
    return std::move(r).error();
  }
  std::unique_lock lock(mutex_);
  const bool got = cv_.wait_for(lock, timeout, [&] { return pending_[id].has_value() || !connected_; });
  std::optional<Json> answer = std::move(pending_[id]);
  pending_.erase(id);
  if (!answer) {
    if (!got) return err(code::timeout, "no reply from obms to '" + std::string(type) + "'");
    return disconnect_reason_ ? *disconnect_reason_ : err(code::disconnected, "connection to obms lost");
  }
  if ((*answer)["type"] == "error") return server_error(*answer);
  return answer->contains("result") ? std::move((*answer)["result"]) : Json::object();
}

common::Result<void> Client::send(std::string_view type, Json fields) {
  Json j = fields.is_object() ? std::move(fields) : Json::object();
  j["type"] = type;
  return write_line(encode(j));
}

common::Result<void> Client::send_raw(std::string_view line) {
  std::string s(line);
  s += '\n';
  return write_line(s);
}

common::Result<std::uint64_t> Client::drive(double left_rad_s, double right_rad_s) {
  // One lock for numbering and sending: lines leave in seq order, which the
  // server's "newer seq wins" rule relies on.
  std::lock_guard lock(write_mutex_);
  const std::uint64_t seq = next_seq_++;
  COMMON_TRY(send_locked(
      encode(Json{{"type", "drive"}, {"seq", seq}, {"left", left_rad_s}, {"right", right_rad_s}, {"sent_ms", sent_ms()}})));
  return seq;
}

common::Result<std::uint64_t> Client::drive_velocity(double linear_m_s, double angular_rad_s) {
  std::uint64_t seq = 0;
  {
    std::lock_guard lock(write_mutex_);
    seq = next_seq_++;
  }
  auto r = write_line(encode(Json{{"type", "drive"},
                                  {"seq", seq},
                                  {"linear_m_s", linear_m_s},
                                  {"angular_rad_s", angular_rad_s},
                                  {"sent_ms", sent_ms()}}));
  if (!r) return std::move(r).error();
  return seq;
}

std::uint64_t Client::sent_ms() const noexcept {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - epoch_).count());
}

std::uint64_t Client::next_seq() const noexcept {
  std::lock_guard lock(write_mutex_);
  return next_seq_;
}

common::Result<void> Client::step(std::uint64_t tick) { return send("step", Json{{"tick", tick}}); }

common::Result<double> Client::ping() {
  const auto start = Clock::now();
  auto r = request("ping", Json{{"sent_ms", sent_ms()}});
  if (!r) return std::move(r).error();
  return std::chrono::duration<double>(Clock::now() - start).count();
}

common::Result<double> Client::subscribe(double rate_hz) {
  auto r = request("subscribe", Json{{"rate_hz", rate_hz}});
  if (!r) return std::move(r).error();
  return (*r).value("rate_hz", 0.0);
}

common::Result<Json> Client::set_mode(std::string_view mode) { return request("set_mode", Json{{"mode", mode}}); }

common::Result<Json> Client::set_learning(bool on) { return request("set_learning", Json{{"on", on}}); }

common::Result<Json> Client::set_learning(bool on, const TeachingSettings& teaching) {
  Json fields{{"on", on}};
  if (teaching.perturb_turn) fields["perturb_turn"] = *teaching.perturb_turn;
  if (teaching.perturb_tau_s) fields["perturb_tau_s"] = *teaching.perturb_tau_s;
  if (teaching.perturb_max_default) fields["perturb_max"] = nullptr;
  else if (teaching.perturb_max) fields["perturb_max"] = *teaching.perturb_max;
  if (teaching.perturb_seed) fields["perturb_seed"] = *teaching.perturb_seed;
  return request("set_learning", std::move(fields));
}

std::optional<Telemetry> Client::next_telemetry(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  return pop_wanted(lock, cv_, telemetry_, connected_, Clock::now() + timeout, [](const Telemetry&) { return true; });
}

std::optional<Telemetry> Client::telemetry_after(std::uint64_t after_tick, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  return pop_wanted(lock, cv_, telemetry_, connected_, Clock::now() + timeout,
                    [&](const Telemetry& t) { return t.tick > after_tick; });
}

void Client::clear_telemetry() {
  std::lock_guard lock(mutex_);
  telemetry_.clear();
}

std::uint64_t Client::telemetry_lost_locally() const {
  std::lock_guard lock(mutex_);
  return telemetry_lost_;
}

std::uint64_t Client::telemetry_rejected() const {
  std::lock_guard lock(mutex_);
  return telemetry_rejected_;
}

std::optional<common::Error> Client::last_telemetry_error() const {
  std::lock_guard lock(mutex_);
  return last_telemetry_error_;
}

void Client::on_telemetry(std::function<void(const Telemetry&)> callback) {
  std::lock_guard lock(mutex_);
  telemetry_callback_ = std::move(callback);
}

std::uint64_t Client::last_reply_seq() const {
  std::lock_guard lock(mutex_);
  return last_reply_seq_;
}

std::optional<Event> Client::next_event(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  return pop_wanted(lock, cv_, events_, connected_, Clock::now() + timeout, [](const Event&) { return true; });
}

std::optional<Event> Client::wait_event(std::string_view name, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  return pop_wanted(lock, cv_, events_, connected_, Clock::now() + timeout,
                    [&](const Event& e) { return e.name == name; });
}

bool Client::connected() const {
  std::lock_guard lock(mutex_);
  return connected_;
}

std::optional<common::Error> Client::disconnect_reason() const {
  std::lock_guard lock(mutex_);
  return disconnect_reason_;
}

void Client::close() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  // Shut down first: it also ends a heartbeat blocked in send().
  if (fd_.valid()) ::shutdown(fd_.get(), SHUT_RDWR);
  if (heartbeat_.joinable()) heartbeat_.join();
  if (reader_.joinable()) reader_.join();
  std::lock_guard lock(mutex_);
  connected_ = false;
  cv_.notify_all();
}

}  // namespace proto
