#include "rcss/monitor.hpp"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>
#include <thread>

#include "common/text.hpp"
#include "proto/text.hpp"
#include "rcss/terminal.hpp"

namespace rcss {
namespace {

using namespace std::chrono_literals;

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

const char* yes_no(bool b) { return b ? "yes" : "no"; }

// Errors retrying cannot fix: report and stop instead of looping forever.
bool is_permanent(const common::Error& e) {
  return e.code == "auth_failed" || e.code == "token" || e.code == "bad_version" || e.code == "usage" ||
         e.code == "lease_held" || e.code == "bad_field" || e.code == "missing_field";
}

}  // namespace

std::string sonar_bar(double range_m, double max_m, int width) {
  if (!(max_m > 0.0) || !std::isfinite(range_m)) return std::string(static_cast<std::size_t>(width), '?');
  const double fraction = std::clamp(range_m / max_m, 0.0, 1.0);
  const int filled = static_cast<int>(std::lround(fraction * width));
  return std::string(static_cast<std::size_t>(filled), '#') + std::string(static_cast<std::size_t>(width - filled), '.');
}

std::string render_frame(const MonitorFrame& f, bool ansi) {
  std::vector<std::string> lines;
  std::string head = "obms " + f.address + "  link " + (f.link_up ? "up" : "DOWN");
  if (f.link_up && f.latency_s) head += "  latency " + fmt("%.1f ms", *f.latency_s * 1000.0);
  if (!f.link_note.empty()) head += "  (" + f.link_note + ")";
  lines.push_back(head);
  if (!f.telemetry) {
    lines.push_back("waiting for telemetry ...");
  } else {
    const proto::Telemetry& t = *f.telemetry;
    std::string op = "none";
    if (t.operator_info) op = t.operator_info->name + " (client " + std::to_string(t.operator_info->client_id) + ")";
    lines.push_back("mode " + t.mode + "   learning " + (t.learning ? "on" : "off") + "   units " +
                    std::to_string(t.units) + "   EMERGENCY STOP " + (t.estop ? "YES" : "no") +
                    (t.fault ? "   FAULT " + *t.fault : std::string()));
    lines.push_back("operator " + op + "   deadman " + yes_no(t.deadman) + "   neutral required " +
                    yes_no(t.neutral_required) + "   intervention " + yes_no(t.intervention));
    lines.push_back("t " + fmt("%.2f s", t.t_s) + "   tick " + std::to_string(t.tick) + "   heading " +
                    fmt("%+.1f deg", t.heading_deg) + "   bumpers " + std::to_string(t.bumpers) + "   received " +
                    std::to_string(f.received));
    lines.push_back("wheels [rad/s]  commanded L " + fmt("%+.2f", t.wheel_cmd_rad_s[0]) + " R " +
                    fmt("%+.2f", t.wheel_cmd_rad_s[1]) + "   measured L " + fmt("%+.2f", t.wheel_meas_rad_s[0]) +
                    " R " + fmt("%+.2f", t.wheel_meas_rad_s[1]));
    // What is being recorded, and what a replay is showing: a user watching
    // a replay must not mistake the recorded sonar for the live robot.
    std::string recording = "recording ";
    if (!t.has_store) recording += "off (no database)";
    else if (t.session_id) recording += "session " + std::to_string(*t.session_id);
    else recording += "no open session";
    if (t.lockstep) recording += "   LOCK-STEP (a client steps the clock)";
    // The episode the robot is in (PROTOCOL.md section 7.2).
    if (t.episode) {
      recording += "   episode " + std::to_string(t.episode->id) + " " + t.episode->kind;
      if (t.episode->parent) recording += " of trial " + std::to_string(*t.episode->parent);
      recording += " since tick " + std::to_string(t.episode->start_tick);
    }
    lines.push_back(recording);
    if (t.replay) {
      const proto::ReplayInfo& r = *t.replay;
      const double done = r.samples > 0 ? 100.0 * static_cast<double>(r.played) / static_cast<double>(r.samples) : 100.0;
      lines.push_back("REPLAY of session " + std::to_string(r.session) + "   sample " + std::to_string(r.played) + "/" +
                      std::to_string(r.samples) + fmt(" (%.0f %%)", done) + "   recorded t " + fmt("%.2f s", r.t_s) +
                      " tick " + std::to_string(r.tick) + " mode " + r.mode + "   rate " +
                      (r.rate > 0.0 ? fmt("%gx", r.rate) : std::string("one sample per tick")));
    }
    if (t.pose) {
      lines.push_back("pose (odometry)   x " + fmt("%+.2f m", t.pose->x_m) + "  y " + fmt("%+.2f m", t.pose->y_m) +
                      "  heading " + fmt("%+.1f deg", t.pose->heading_deg));
    }
    if (t.truth) {
      lines.push_back("pose (sim truth)  x " + fmt("%+.2f m", t.truth->x_m) + "  y " + fmt("%+.2f m", t.truth->y_m) +
                      "  heading " + fmt("%+.1f deg", t.truth->heading_deg));
    }
    if (t.battery) {
      // The battery line: what a person needs to decide whether to drive home.
      const proto::BatteryInfo& b = *t.battery;
      const auto value = [](const std::optional<double>& v, const char* format) { return v ? fmt(format, *v) : std::string("?"); };
      std::string line = "battery " + (b.level == "ok" ? b.level : "** " + b.level + " **") + "  " +
                         value(b.charge ? std::optional<double>(*b.charge * 100.0) : std::nullopt, "%.0f %%") + "  " +
                         value(b.voltage_v, "%.2f V") + "  " + value(b.current_a, "%.2f A");
      if (b.temperature_c) line += "  " + fmt("%.1f degC", *b.temperature_c);
      if (b.remaining_s) line += "  " + fmt("%.0f min to critical", *b.remaining_s / 60.0);
      if (b.reason) line += "  (" + *b.reason + ")";
      lines.push_back(line);
    }
    lines.push_back("sonar [m]");
    for (std::size_t i = 0; i < t.sonar_m.size(); ++i) {
      // An angle nobody told us is shown as unknown, never as a made-up +0.
      const std::string angle = i < f.sonar_angles_deg.size() ? fmt("  %+5.0f deg ", f.sonar_angles_deg[i]) : "      ? deg ";
      const double max = i < f.sonar_max_m.size() ? f.sonar_max_m[i] : 3.0;
      lines.push_back(angle + fmt("%5.2f |", t.sonar_m[i]) + sonar_bar(t.sonar_m[i], max, 30) + "|");
    }
  }
  std::string out;
  if (!f.keys.empty()) lines.push_back(f.keys + (f.key_note.empty() ? "" : "   " + f.key_note));
  if (ansi) out += "\x1b[H";
  for (const auto& line : lines) {
    // The lines quote obms (mode, operator name, fault, error messages):
    // escaped here, once, so none of it can move the cursor or clear the screen.
    out += common::escape_text(line);
    if (ansi) out += "\x1b[K";
    out += '\n';
  }
  if (ansi) out += "\x1b[J";  // clear what a longer previous frame left below
  return out;
}

common::Duration Backoff::next() noexcept {
  const common::Duration wait = next_;
  next_ = std::min(max_, next_ * 2);
  return wait;
}

common::Result<void> run_monitor(const MonitorOptions& o, const EnvLookup& env, std::FILE* out, int& signal_out) {
  signal_out = 0;
  auto watch = SignalWatch::install();
  if (!watch) return std::move(watch).error();
  const bool ansi = !o.json && ::isatty(::fileno(out)) != 0;
  Backoff backoff(common::from_seconds(o.reconnect_initial_s), common::from_seconds(o.reconnect_max_s));
  MonitorFrame frame;
  frame.address = o.link.connect;
  bool ever_connected = false;
  if (ansi) std::fputs("\x1b[2J", out);
  // Raw mode after the signal handlers, so a signal always restores it.
  std::unique_ptr<RawTerminal> raw;
  if (o.keys_fd >= 0) {
    auto r = RawTerminal::enter(o.keys_fd);
    if (!r) return std::move(r).error();
    raw = std::move(*r);
    frame.keys = "keys: e emergency stop, q quit";
  }

  const auto show = [&] {
    if (o.json) return;
    const std::string text = render_frame(frame, ansi);
    std::fputs(text.c_str(), out);
    if (!ansi) std::fputs("\n", out);
    std::fflush(out);
  };
  // Sleeps up to `d`, returning early (true) on a terminating signal.
  const auto interrupted_wait = [&](common::Duration d) {
    const auto end = std::chrono::steady_clock::now() + d;
    while (std::chrono::steady_clock::now() < end) {
      if (const int sig = (*watch)->take(); sig != 0 && sig != SIGTSTP) {
        signal_out = sig;
        return true;
      } else if (sig == SIGTSTP) {
        (*watch)->suspend_self();
      }
      std::this_thread::sleep_for(20ms);
    }
    return false;
  };

  for (;;) {
    auto link = open_link(o.link, env);
    if (!link) {
      // The first connection must work (a wrong address or a daemon that is
      // down is reported at once); errors retrying cannot fix end it too.
      if (!ever_connected || is_permanent(link.error())) return std::move(link).error();
      const common::Duration wait = backoff.next();
      frame.link_up = false;
      frame.link_note = link.error().message + "; retry in " + fmt("%.1f s", common::to_seconds(wait));
      if (o.json) std::fprintf(stderr, "rcss: link down: %s\n", common::escape_text(frame.link_note).c_str());
      show();
      if (interrupted_wait(wait)) return {};
      continue;
    }
    ever_connected = true;
    backoff.reset();
    proto::Client& client = **link;
    frame.link_up = true;
    frame.link_note.clear();
    // Checked by the client library's welcome decoder: one value per sonar.
    frame.sonar_angles_deg = client.welcome().sonar_angles_deg;
    frame.sonar_max_m = client.welcome().sonar_max_m;
    if (auto r = client.subscribe(o.telemetry_hz); !r) {
      if (is_permanent(r.error())) return std::move(r).error();
      continue;
    }
    auto last_ping = std::chrono::steady_clock::now() - 1h;
    while (client.connected()) {
      if (const int sig = (*watch)->take(); sig != 0) {
        if (sig == SIGTSTP) {
          (*watch)->suspend_self();
        } else {
          signal_out = sig;
          return {};
        }
      }
      while (client.next_event(0ms)) {
      }  // events show up in telemetry; drain so they do not pile up
      if (raw) {
        pollfd p{raw->fd(), POLLIN, 0};
        if (::poll(&p, 1, 0) > 0) {
          std::array<unsigned char, 64> bytes{};
          const ssize_t n = ::read(raw->fd(), bytes.data(), bytes.size());
          if (n <= 0) return {};  // the terminal closed
          for (ssize_t i = 0; i < n; ++i) {
            const unsigned char b = bytes[static_cast<std::size_t>(i)];
            if (b == 'q' || b == 'Q' || b == 0x04) return {};
            if (b == 0x03) {  // Ctrl-C is a byte in raw mode: end as the signal would
              signal_out = SIGINT;
              return {};
            }
            if (b == 'e' || b == 'E') {
              auto r = client.request("estop");
              frame.key_note = r ? "estop sent: mode " + r->value("mode", std::string("?"))
                                 : "estop refused: " + r.error().message;
              show();
            }
          }
        }
      }
      if (std::chrono::steady_clock::now() - last_ping >= 1s) {
        last_ping = std::chrono::steady_clock::now();
        if (auto rtt = client.ping()) frame.latency_s = *rtt;
      }
      auto t = client.next_telemetry(100ms);
      if (!t) continue;
      ++frame.received;
      if (o.json) {
        std::fputs(proto::printable_json(proto::to_json(*t)).c_str(), out);
        std::fputc('\n', out);
        std::fflush(out);
      }
      frame.telemetry = std::move(*t);
      show();
      if (o.count && frame.received >= *o.count) return {};
    }
    const auto why = client.disconnect_reason();
    frame.link_up = false;
    frame.link_note = why ? why->message : "connection lost";
    if (o.json) std::fprintf(stderr, "rcss: link down: %s; reconnecting\n", common::escape_text(frame.link_note).c_str());
    show();
    if (interrupted_wait(backoff.next())) return {};
  }
}

}  // namespace rcss
