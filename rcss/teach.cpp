#include "rcss/teach.hpp"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <fstream>

#include "common/text.hpp"
#include "proto/client.hpp"
#include "proto/text.hpp"
#include "rcss/drive.hpp"
#include "rcss/keyboard.hpp"
#include "rcss/terminal.hpp"

namespace rcss {
namespace {

using namespace std::chrono_literals;
using Json = proto::Json;

std::uint64_t count_of(const Json& counts, const char* key) {
  return counts.contains(key) && counts[key].is_number_unsigned() ? counts[key].get<std::uint64_t>() : 0;
}

EpisodeCounts counts_from(const Json& counts) {
  EpisodeCounts c;
  c.demonstrations = count_of(counts, "demonstrations");
  c.discarded = count_of(counts, "discarded");
  c.trials = count_of(counts, "trials");
  c.successes = count_of(counts, "successes");
  c.takeovers = count_of(counts, "takeovers");
  c.corrections = count_of(counts, "corrections");
  c.resets = count_of(counts, "resets");
  return c;
}

std::string str(const Json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? common::escape_text(j[key].get<std::string>()) : std::string();
}

// The session: state from telemetry, events and replies; one poll loop.
class Teach {
 public:
  Teach(proto::Client& client, RawTerminal& terminal, std::FILE* out, const TeachOptions& options)
      : client_(client),
        terminal_(terminal),
        tty_(terminal.fd()),
        out_(out),
        options_(options),
        keys_(options.teleop, options.keys.linear_step, options.keys.angular_step),
        scheduler_(options.schedule) {}

  TeachOutcome run(SignalWatch* signals);

 private:
  void say(const std::string& line) {
    std::fprintf(out_, "\r\x1b[K%s\r\n", line.c_str());
    shown_.clear();  // the status line goes below it again
    draw();
  }
  void draw() {
    std::string s = counts_text(counts_, units_) + "  | mode " + mode_;
    if (episode_) {
      s += "  episode " + std::to_string(episode_->id) + " " + episode_->kind;
    } else {
      s += "  no episode";
    }
    if (driving() && options_.stick == nullptr) {
      const Twist t = keys_.twist();
      char v[64];
      std::snprintf(v, sizeof v, "  drive %+.2f m/s %+.2f rad/s", t.linear_m_s, t.angular_rad_s);
      s += v;
    }
    if (s == shown_) return;
    std::fprintf(out_, "\r\x1b[K%s", s.c_str());
    std::fflush(out_);
    shown_ = s;
  }
  // Drive commands go out in teleop, and in autonomous once the operator
  // pressed a drive key (that is the takeover); never in idle or a stop.
  bool driving() const { return mode_ == "teleop" || (mode_ == "autonomous" && intervening_); }
  void fresh_drive() {
    keys_.stop();
    if (options_.stick != nullptr) {
      // A fresh press is needed, but a deadman already released counts as
      // released: the gate sees the present state now, not at the next record.
      options_.stick->require_fresh_input();
      (void)options_.stick->desired(common::Duration{0});
    }
    scheduler_.reset();
    neutral_pending_ = true;
    intervening_ = false;
  }
  void refresh_counts() {
    auto s = client_.request("status");
    if (!s) return;
    if (s->contains("episodes") && (*s)["episodes"].is_object()) counts_ = counts_from((*s)["episodes"]);
    if (s->contains("mode") && (*s)["mode"].is_string()) mode_ = (*s)["mode"].get<std::string>();
    if (s->contains("units") && (*s)["units"].is_number_unsigned()) units_ = (*s)["units"].get<std::uint32_t>();
  }
  // A request's reply, or its error said on screen (the session goes on).
  std::optional<Json> ask(const char* what, const std::string& type, Json fields = Json::object(),
                          std::chrono::milliseconds timeout = 5s) {
    // The robot is stopped while we wait: nothing is sent meanwhile.
    auto r = client_.request(type, std::move(fields), timeout);
    if (!r) {
      say(std::string(what) + " refused: " + common::escape_text(r.error().message));
      return std::nullopt;
    }
    return std::move(*r);
  }
  void episode_reply(const Json& r) {
    if (r.contains("counts") && r["counts"].is_object()) counts_ = counts_from(r["counts"]);
  }
  void act(TeachAction a);
  std::optional<common::Error> pump_events();

  proto::Client& client_;
  RawTerminal& terminal_;
  int tty_;
  std::FILE* out_;
  const TeachOptions& options_;
  KeyDecoder decoder_;
  KeyboardTeleop keys_;
  CommandScheduler scheduler_;
  bool neutral_pending_ = true;
  bool intervening_ = false;
  std::string mode_ = "?";
  std::uint32_t units_ = 0;
  EpisodeCounts counts_;
  std::optional<proto::EpisodeInfo> episode_;
  std::optional<proto::PlanarPose> truth_;
  std::size_t next_start_ = 0;
  std::string shown_;
  bool quit_ = false;
};

void Teach::act(TeachAction a) {
  switch (a) {
    case TeachAction::none:
      return;
    case TeachAction::help:
      say(teach_keys_help());
      return;
    case TeachAction::demonstration:
    case TeachAction::trial:
    case TeachAction::reset_episode: {
      const char* kind = a == TeachAction::demonstration ? "demonstration" : a == TeachAction::trial ? "trial" : "reset";
      auto r = ask("start", "episode_start", Json{{"kind", kind}});
      if (!r) return;
      episode_reply(*r);
      const Json e = r->value("episode", Json::object());
      proto::EpisodeInfo info;
      info.id = e.value("id", std::uint64_t{0});
      info.kind = kind;
      info.start_tick = e.value("start_tick", std::uint64_t{0});
      episode_ = info;
      mode_ = a == TeachAction::trial ? "autonomous" : "teleop";
      fresh_drive();
      say("episode " + std::to_string(info.id) + " (" + kind + ") started" +
          (a == TeachAction::trial ? ": the network drives; a drive key takes over (a correction)" : ": drive"));
      return;
    }
    case TeachAction::success:
    case TeachAction::failure:
    case TeachAction::discard: {
      Json fields{{"outcome", a == TeachAction::success ? "success" : a == TeachAction::failure ? "failure" : "aborted"}};
      // Only what taught something can be undone (PROTOCOL.md 7.2).
      const bool undo = a == TeachAction::discard && episode_ &&
                        (episode_->kind == "demonstration" || episode_->kind == "correction");
      if (undo) fields["discard"] = true;
      auto r = ask("end", "episode_end", fields);
      if (!r) return;
      episode_reply(*r);
      const Json e = r->value("episode", Json::object());
      episode_.reset();
      fresh_drive();
      if (auto s = r->value("episode", Json::object()); s.contains("units_end") && s["units_end"].is_number_unsigned()) {
        units_ = s["units_end"].get<std::uint32_t>();
      }
      refresh_counts();  // the mode after the end (idle, or the stop in force)
      say("episode " + std::to_string(e.value("id", std::uint64_t{0})) + " (" + str(e, "kind") + ") ended: " +
          str(e, "outcome") + (e.value("discarded", false) ? ", discarded (the network is back to its start)" : ""));
      return;
    }
    case TeachAction::consolidate: {
      auto r = ask("consolidate", "model_consolidate", Json::object(), 2min);
      if (!r) return;
      say("consolidated " + proto::printable_json(r->value("units", Json())) + " units over " +
          proto::printable_json(r->value("samples", Json())) + " samples: rmse " +
          proto::printable_json(r->value("rmse_before", Json())) + " -> " +
          proto::printable_json(r->value("rmse_after", Json())));
      return;
    }
    case TeachAction::save: {
      auto r = ask("save", "model_save",
                   options_.model_name.empty() ? Json::object() : Json{{"name", options_.model_name}});
      if (!r) return;
      say("saved " + proto::printable_json(r->value("units", Json())) + " units to " + str(*r, "path"));
      return;
    }
    case TeachAction::place: {
      if (options_.starts.empty()) {
        say("place: no starts known: obms runs no simulator, or is too old to tell its world's starts (welcome "
            "world_starts); rcss teach --world FILE reads them from the world file");
        return;
      }
      const proto::PlanarPose p = options_.starts[next_start_ % options_.starts.size()];
      auto r = ask("place", "sim_place", Json{{"x", p.x_m}, {"y", p.y_m}, {"heading_deg", p.heading_deg}});
      if (!r) return;
      ++next_start_;
      char line[128];
      std::snprintf(line, sizeof line, "placed at start %zu: x %.2f m, y %.2f m, heading %.0f deg",
                    (next_start_ - 1) % options_.starts.size() + 1, p.x_m, p.y_m, p.heading_deg);
      std::string text = line;
      if (mode_ == "estop") {  // lifted free of what it hit: clear the stop too
        if (auto m = ask("reset", "reset")) {
          mode_ = str(*m, "mode");
          text += "; stop cleared";
        }
      }
      say(text);
      return;
    }
    case TeachAction::estop:
      if (auto r = ask("estop", "estop")) {
        mode_ = str(*r, "mode");
        fresh_drive();
        say("emergency stop (r clears it)");
      }
      return;
    case TeachAction::clear_stop:
      if (auto r = ask("reset", "reset")) {
        mode_ = str(*r, "mode");
        say("stop cleared: mode " + mode_);
      }
      return;
  }
}

// Events and telemetry since the last call; an error ends the session.
std::optional<common::Error> Teach::pump_events() {
  bool counts_stale = false;
  while (auto event = client_.next_event(0ms)) {
    if (event->name == "error") {
      auto e = event->decode_error();
      // A drive the daemon refused (late, stale, before neutral, a mode
      // that just changed): the next command, 50 ms later, counts.
      if (e && e->code == proto::ErrorCode::neutral_required) {
        scheduler_.reset();
        neutral_pending_ = true;
      }
      continue;
    }
    auto typed = event->decode_event();
    if (!typed) continue;
    if (const auto* lost = std::get_if<proto::LeaseLostEvent>(&*typed)) {
      const std::string by = lost->by ? " by '" + common::escape_text(lost->by->name) + "'" : std::string();
      return common::Error{"lease_lost", "the operator lease was " +
                                             (lost->reason == "timed_out" ? std::string("released (the link stalled)")
                                                                          : "taken" + by) +
                                             "; rcss teach ended"};
    }
    if (const auto* m = std::get_if<proto::ModeEvent>(&*typed)) {
      if (event->seq <= client_.last_reply_seq()) continue;  // history: the reply that followed said more
      mode_ = m->mode;
      if (m->mode == "estop" || m->mode == "fault") {
        fresh_drive();
        say("robot stopped: " + common::escape_text(m->mode) + " (" + common::escape_text(m->reason) +
            "); p places it at a start and clears the stop, or end the episode");
      } else if (m->mode == "idle") {
        fresh_drive();
      }
    } else if (std::holds_alternative<proto::DeadmanEvent>(*typed)) {
      keys_.stop();
      if (options_.stick != nullptr) {
        options_.stick->require_fresh_input();
        (void)options_.stick->desired(common::Duration{0});  // as in fresh_drive()
      }
      scheduler_.reset();
      neutral_pending_ = true;
    } else if (const auto* ep = std::get_if<proto::EpisodeEvent>(&*typed)) {
      // Our own starts and ends are in the replies; a takeover is not.
      if (ep->action == "start" && ep->kind == "correction") {
        proto::EpisodeInfo info;
        info.id = ep->id;
        info.kind = ep->kind;
        info.parent = ep->parent;
        info.start_tick = ep->start_tick;
        episode_ = info;
        say("trial " + std::to_string(ep->parent.value_or(0)) + " taken over (failure): correction " +
            std::to_string(ep->id) + " started, learning on");
      }
      counts_stale = true;
    } else if (const auto* down = std::get_if<proto::ShutdownEvent>(&*typed)) {
      return common::Error{"disconnected", "obms is shutting down (" + common::escape_text(down->reason) +
                                               "); rcss teach ended"};
    }
  }
  if (counts_stale) refresh_counts();
  std::optional<proto::Telemetry> latest;
  while (auto t = client_.next_telemetry(0ms)) latest = std::move(t);
  if (latest) {
    units_ = latest->units;
    truth_ = latest->truth;
  }
  if (!client_.connected()) {
    auto why = client_.disconnect_reason();
    common::Error e = why ? *why : common::Error{"disconnected", "connection to obms lost"};
    e.code = "disconnected";
    e.message += "; rcss teach ended (the robot stops by itself)";
    return e;
  }
  return std::nullopt;
}

TeachOutcome Teach::run(SignalWatch* signals) {
  TeachOutcome out;
  const auto finish = [&](TeachOutcome& o) {
    o.counts = counts_;
    o.units = units_;
    if (episode_) o.open_episode = episode_->id;
    return o;
  };
  if (auto r = client_.subscribe(10.0); !r) {
    out.error = r.error();
    return finish(out);
  }
  refresh_counts();
  {
    auto s = client_.request("status");
    if (s && s->contains("episode") && (*s)["episode"].is_object()) {
      const Json& e = (*s)["episode"];
      proto::EpisodeInfo info;
      info.id = e.value("id", std::uint64_t{0});
      info.kind = e.value("kind", std::string());
      info.start_tick = e.value("start_tick", std::uint64_t{0});
      episode_ = info;
    }
  }
  std::fprintf(out_, "rcss teach: %s\r\n", teach_keys_help());
  draw();
  const auto send_stop = [&] {
    if (driving() && scheduler_.last_sent()) (void)client_.drive(0.0, 0.0);
  };
  const common::SteadyClock clock;  // one epoch for the scheduler's times
  common::Duration last_byte{0};
  for (;;) {
    const common::Duration now = clock.now();
    if (signals != nullptr) {
      if (const int sig = signals->take(); sig != 0) {
        send_stop();
        if (sig == SIGTSTP) {  // the shell gets its terminal back; on fg the speed is zero
          std::fputs("\r\n[suspended: robot stopped]\r\n", out_);
          std::fflush(out_);
          terminal_.restore();
          signals->suspend_self();
          terminal_.reapply();
          fresh_drive();
          shown_.clear();
          continue;
        }
        out.signal = sig;
        return finish(out);
      }
    }
    pollfd p{tty_, POLLIN, 0};
    if (::poll(&p, 1, 0) > 0) {
      std::array<unsigned char, 64> bytes{};
      const ssize_t n = ::read(tty_, bytes.data(), bytes.size());
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
        send_stop();
        out.error = common::Error{"terminal", "the terminal closed; stop sent"};
        return finish(out);
      }
      for (ssize_t i = 0; i < n && !quit_; ++i) {
        const unsigned char b = bytes[static_cast<std::size_t>(i)];
        if (!decoder_.in_sequence()) {
          if (const TeachAction a = teach_action(b); a != TeachAction::none) {
            act(a);
            continue;
          }
        }
        if (auto key = decoder_.feed(b)) {
          if (!keys_.apply(*key)) {
            quit_ = true;
          } else if (options_.stick == nullptr && *key != Key::other && *key != Key::stop &&
                     mode_ == "autonomous" && !intervening_) {
            intervening_ = true;  // the first drive key of a trial takes over
            scheduler_.reset();
            neutral_pending_ = true;
          }
        }
      }
      if (n > 0) last_byte = now;
    } else if (decoder_.in_sequence() && now - last_byte > 50ms) {
      (void)decoder_.flush();
    }
    if (options_.stick != nullptr) {
      if (options_.stick->service(now) == SourceStatus::device_lost) {
        send_stop();
        out.error = common::Error{"joystick", options_.stick->loss_reason() + "; stop sent"};
        return finish(out);
      }
      if (options_.take_presses) {
        for (const std::size_t b : options_.take_presses()) {
          for (const auto& [button, action] : options_.buttons) {
            if (button == b) act(action);
          }
        }
      }
    }
    if (quit_) {
      send_stop();
      return finish(out);
    }
    if (auto e = pump_events()) {
      out.error = std::move(e);
      return finish(out);
    }
    if (options_.stick != nullptr && mode_ == "autonomous" && !intervening_ &&
        !options_.stick->desired(now).is_zero()) {
      intervening_ = true;  // the deadman held and the stick pushed during a trial: takeover
      scheduler_.reset();
      neutral_pending_ = true;
    }
    if (driving()) {
      // obms moves only after a neutral command: the first one is (0, 0).
      const WheelCommand wanted = neutral_pending_   ? WheelCommand{}
                                  : options_.stick ? options_.stick->desired(now)
                                                   : keys_.command();
      if (auto c = scheduler_.poll(now, wanted)) {
        if (auto r = client_.drive(c->left_rad_s, c->right_rad_s); !r) {
          out.error = std::move(r).error();
          return finish(out);
        }
        neutral_pending_ = false;
      }
    }
    draw();
    pollfd fds[3];
    nfds_t nf = 0;
    fds[nf++] = pollfd{tty_, POLLIN, 0};
    if (options_.stick != nullptr && options_.stick->fd() >= 0) fds[nf++] = pollfd{options_.stick->fd(), POLLIN, 0};
    if (signals != nullptr) fds[nf++] = pollfd{signals->fd(), POLLIN, 0};
    int wait_ms = 50;  // daemon events are noticed promptly
    if (driving()) {
      const auto due = std::chrono::ceil<std::chrono::milliseconds>(scheduler_.next_due() - clock.now());
      wait_ms = static_cast<int>(std::clamp<std::int64_t>(due.count(), 0, 50));
    }
    (void)::poll(fds, nf, wait_ms);
  }
}

}  // namespace

TeachAction teach_action(unsigned char byte) noexcept {
  switch (byte) {
    case '1': return TeachAction::demonstration;
    case '2': return TeachAction::trial;
    case '3': return TeachAction::reset_episode;
    case 'y': case 'Y': return TeachAction::success;
    case 'n': case 'N': return TeachAction::failure;
    case 'x': case 'X': return TeachAction::discard;
    case 'c': case 'C': return TeachAction::consolidate;
    case 'm': case 'M': return TeachAction::save;
    case 'p': case 'P': return TeachAction::place;
    case 'e': case 'E': return TeachAction::estop;
    case 'r': case 'R': return TeachAction::clear_stop;
    case 'h': case 'H': case '?': return TeachAction::help;
    default: return TeachAction::none;
  }
}

const char* teach_keys_help() noexcept {
  return "1 demonstration, 2 trial, 3 reset; y success, n failure, x discard; c consolidate, m save; "
         "p place at next start (sim; clears a bump's stop), e estop, r clear stop; "
         "arrows/WASD drive (in a trial: take over), space stops; h help, q quit";
}

std::string counts_text(const EpisodeCounts& c, std::uint32_t units) {
  char line[256];
  std::snprintf(line, sizeof line,
                "demos %llu (discarded %llu)  trials %llu  successes %llu  takeovers %llu  corrections %llu  "
                "resets %llu  units %u",
                static_cast<unsigned long long>(c.demonstrations), static_cast<unsigned long long>(c.discarded),
                static_cast<unsigned long long>(c.trials), static_cast<unsigned long long>(c.successes),
                static_cast<unsigned long long>(c.takeovers), static_cast<unsigned long long>(c.corrections),
                static_cast<unsigned long long>(c.resets), units);
  return line;
}

common::Result<std::vector<proto::PlanarPose>> read_world_starts(const std::string& path) {
  std::ifstream in(path);
  if (!in) return common::fail("usage", "teach --world " + path + ": cannot read the file");
  const Json world = Json::parse(in, nullptr, false);
  if (world.is_discarded() || !world.is_object()) {
    return common::fail("usage", "teach --world " + path + ": not a JSON world file");
  }
  const Json starts = world.value("starts", Json::array());
  std::vector<proto::PlanarPose> out;
  for (std::size_t i = 0; i < starts.size(); ++i) {
    const Json& s = starts[i];
    if (!s.is_array() || s.size() != 3 || !s[0].is_number() || !s[1].is_number() || !s[2].is_number()) {
      return common::fail("usage", "teach --world " + path + ": starts[" + std::to_string(i) +
                                       "] is not [x, y, heading_deg]");
    }
    out.push_back({s[0].get<double>(), s[1].get<double>(), s[2].get<double>()});
  }
  if (out.empty()) return common::fail("usage", "teach --world " + path + ": the world has no starts");
  return out;
}

TeachOutcome run_teach(proto::Client& client, RawTerminal& terminal, std::FILE* out, SignalWatch* signals,
                       const TeachOptions& options) {
  Teach teach(client, terminal, out, options);
  return teach.run(signals);
}

}  // namespace rcss
