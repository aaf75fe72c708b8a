// rcss, the remote control and supervision client (issue 5, paper section 2.2).
// Every error is one line on stderr and an exit status from exit_codes.hpp;
// exceptions stop here. Over 500 lines because it is the command line: one
// small function per subcommand and their CLI11 wiring, read top to bottom.

// GCC 12 reports a false -Wnull-dereference inside CLI11's string split
// (CLI/StringTools.hpp, a std::vector<std::string> growing) once inlined
// here; it shows in CI's ThreadSanitizer unity batch of rcss.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <unistd.h>

#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/version.hpp"
#include "common/text.hpp"
#include "proto/client.hpp"
#include "proto/text.hpp"
#include "rcss/config.hpp"
#include "rcss/drive.hpp"
#include "rcss/drive_sources.hpp"
#include "rcss/fleet.hpp"
#include "rcss/exit_codes.hpp"
#include "rcss/link.hpp"
#include "rcss/monitor.hpp"
#include "rcss/teach.hpp"
#include "rcss/terminal.hpp"

namespace {

using namespace std::chrono_literals;
using rcss::ExitCode;
using rcss::Role;
using Json = proto::Json;

// An error that ends the process: one line, one status.
struct Failure {
  common::Error error;
};

// Messages often quote what obms sent (a holder's name, a server's error):
// escaped, so no peer can put control sequences on the user's terminal.
int report(const common::Error& e) {
  std::fprintf(stderr, "rcss: %s\n", common::escape_text(e.message).c_str());
  return rcss::to_int(rcss::exit_code_for(e));
}

// A value from the wire as the tables print it; strings are escaped
// (common/text.hpp), so a name or note cannot act on the terminal.
std::string text_of(const Json& v) {
  if (v.is_string()) return common::escape_text(v.get<std::string>());
  if (v.is_null()) return "none";
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  return proto::printable_json(v);
}

// Command-line values; empty/unset = take from the environment or config.
struct Globals {
  std::string config_path;
  std::string connect;
  std::string token_file;
  std::string role;
  std::string name;
  bool takeover = false;
  double timeout_s = 5.0;
};

class App {
 public:
  explicit App(rcss::EnvLookup env) : env_(std::move(env)) {}

  // Loads config, then environment, then command line.
  void resolve(const Globals& g) {
    globals_ = g;
    std::optional<std::string> path = g.config_path.empty() ? rcss::default_config_path(env_) : g.config_path;
    if (path) {
      const bool must_exist = !g.config_path.empty() || env_("RCSS_CONFIG").has_value();
      auto loaded = rcss::load_config_file(*path, must_exist);
      if (!loaded) throw Failure{loaded.error()};
      config_ = std::move(*loaded);
    }
    if (auto r = rcss::apply_env(config_, env_); !r) throw Failure{r.error()};
    if (!g.connect.empty()) {
      if (auto hp = rcss::parse_host_port(g.connect); !hp) throw Failure{{"usage", "--connect: " + hp.error().message}};
      config_.connect = g.connect;
    }
    if (!g.token_file.empty()) {
      config_.token_file = g.token_file;
      config_.monitor_token_file = g.token_file;
    }
    if (!g.role.empty()) {
      auto role = rcss::parse_role(g.role, "--role");
      if (!role) throw Failure{role.error()};
      config_.role = *role;
    }
    if (!(g.timeout_s > 0.0 && g.timeout_s <= 600.0)) {
      throw Failure{{"usage", "--timeout " + std::to_string(g.timeout_s) + " must be in (0, 600] seconds"}};
    }
  }

  rcss::LinkSettings link_settings(Role default_role) const {
    rcss::LinkSettings s;
    s.connect = config_.connect;
    s.role = config_.role.value_or(default_role);
    s.token_file = rcss::token_file_for(config_, s.role, env_);
    s.takeover = globals_.takeover;
    s.name = globals_.name;
    s.timeout = std::chrono::milliseconds(static_cast<std::int64_t>(globals_.timeout_s * 1000.0));
    return s;
  }

  std::unique_ptr<proto::Client> connect(Role default_role) const {
    auto client = rcss::open_link(link_settings(default_role), env_);
    if (!client) throw Failure{client.error()};
    return std::move(*client);
  }

  static Json must(common::Result<Json> r) {
    if (!r) throw Failure{r.error()};
    return std::move(*r);
  }

  int status(bool json) {
    auto client = connect(Role::monitor);
    const Json s = must(client->request("status"));
    if (json) {
      std::printf("%s\n", proto::printable_json(s).c_str());
      return 0;
    }
    for (const auto& [key, value] : s.items()) {
      if (key == "operator" && value.is_object()) {
        std::printf("%-18s %s (client %s)\n", "operator", text_of(value.value("name", Json())).c_str(),
                    text_of(value.value("client_id", Json())).c_str());
      } else if (value.is_object()) {
        std::string line;
        for (const auto& [k, v] : value.items()) line += common::escape_text(k) + " " + text_of(v) + "  ";
        std::printf("%-18s %s\n", common::escape_text(key).c_str(), line.c_str());
      } else if (key == "learning" && value.is_boolean()) {
        std::printf("%-18s %s\n", key.c_str(), value.get<bool>() ? "on" : "off");
      } else {
        std::printf("%-18s %s\n", common::escape_text(key).c_str(), text_of(value).c_str());
      }
    }
    return 0;
  }

  int mode(const std::string& target, std::optional<double> hold_s) {
    auto client = connect(Role::control);
    const Json r = must(client->set_mode(target));
    std::printf("mode %s (was %s)\n", text_of(r.value("mode", Json())).c_str(),
                text_of(r.value("previous", Json())).c_str());
    std::fflush(stdout);
    if (!client->welcome().takes_drive(target)) return 0;
    // obms returns a moving mode to idle when its operator goes (PROTOCOL.md
    // section 4), so rcss holds the lease for as long as the mode should last.
    char hold_text[64] = "until Ctrl-C";
    if (hold_s) std::snprintf(hold_text, sizeof hold_text, "for %g s", *hold_s);
    std::fprintf(stderr, "rcss: holding the operator lease in %s %s; obms returns to idle when rcss exits\n",
                 target.c_str(), hold_text);
    auto watch = rcss::SignalWatch::install();
    if (!watch) throw Failure{watch.error()};
    const auto end = std::chrono::steady_clock::now() +
                     (hold_s ? std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                   std::chrono::duration<double>(*hold_s))
                             : std::chrono::steady_clock::duration::max() / 2);
    while (std::chrono::steady_clock::now() < end) {
      if (const int sig = (*watch)->take(); sig == SIGTSTP) {
        (*watch)->suspend_self();  // no drive commands: the robot stands still meanwhile
      } else if (sig != 0) {
        (void)client->set_mode("idle");
        client->close();
        watch->reset();
        rcss::reraise(sig);
      }
      bool restart = false;
      rcss::ClientDriveLink events(*client);
      if (auto c = events.check(restart); !c) throw Failure{c.error()};
      std::this_thread::sleep_for(20ms);
    }
    const Json back = must(client->set_mode("idle"));
    std::printf("mode %s (hold ended)\n", text_of(back.value("mode", Json())).c_str());
    return 0;
  }

  int learn(bool on) {
    auto client = connect(Role::control);
    const Json r = must(client->set_learning(on));
    std::printf("learning %s\n", r.value("learning", false) ? "on" : "off");
    return 0;
  }

  int estop() {
    auto link = rcss::open_link(link_settings(Role::control), env_);
    if (!link && link.error().code == "lease_held" && !config_.role) {
      // Someone else drives: a monitor may still stop the robot when the
      // daemon allows it ([server] monitor_may_estop).
      link = rcss::open_link(link_settings(Role::monitor), env_);
    }
    if (!link) throw Failure{link.error()};
    const Json r = must((*link)->request("estop"));
    std::printf("emergency stop: mode %s\n", text_of(r.value("mode", Json())).c_str());
    return 0;
  }

  int reset() {
    auto client = connect(Role::control);
    const Json r = must(client->request("reset"));
    std::printf("reset: mode %s\n", text_of(r.value("mode", Json())).c_str());
    return 0;
  }

  int odometry_reset(double x_m, double y_m, double heading_deg) {
    auto client = connect(Role::control);
    const Json r = must(client->request("odometry_reset", Json{{"x", x_m}, {"y", y_m}, {"heading_deg", heading_deg}}));
    std::printf("odometry: x %s m, y %s m, heading %s deg\n", text_of(r.value("x", Json())).c_str(),
                text_of(r.value("y", Json())).c_str(), text_of(r.value("heading_deg", Json())).c_str());
    return 0;
  }

  int sim_place(double x_m, double y_m, double heading_deg, bool then_reset) {
    // In estop this lifts the simulated robot free of what it hit (the
    // bumpers release); --reset then clears the stop in the same lease.
    auto client = connect(Role::control);
    const Json r = must(client->request("sim_place", Json{{"x", x_m}, {"y", y_m}, {"heading_deg", heading_deg}}));
    std::printf("placed at x %s m, y %s m, heading %s deg\n", text_of(r.value("x", Json())).c_str(),
                text_of(r.value("y", Json())).c_str(), text_of(r.value("heading_deg", Json())).c_str());
    if (then_reset) {
      const Json m = must(client->request("reset"));
      std::printf("reset: mode %s\n", text_of(m.value("mode", Json())).c_str());
    }
    return 0;
  }

  static void print_episode(const Json& r) {
    const Json e = r.value("episode", Json::object());
    const Json n = r.value("counts", Json::object());
    std::printf("episode %s (%s) %s at tick %s%s; demonstrations %s, discarded %s, trials %s, successes %s\n",
                text_of(e.value("id", Json())).c_str(), text_of(e.value("kind", Json())).c_str(),
                e.value("outcome", Json()).is_null() ? "started" : "ended",
                text_of(e.value("end_tick", Json()).is_null() ? e.value("start_tick", Json()) : e["end_tick"]).c_str(),
                e.value("outcome", Json()).is_null()
                    ? ""
                    : (": " + text_of(e["outcome"]) + (e.value("discarded", false) ? ", discarded" : "")).c_str(),
                text_of(n.value("demonstrations", Json())).c_str(), text_of(n.value("discarded", Json())).c_str(),
                text_of(n.value("trials", Json())).c_str(), text_of(n.value("successes", Json())).c_str());
  }

  int episode(bool start, const std::string& what, const std::string& reason, const std::string& note, bool discard,
              bool json) {
    auto client = connect(Role::control);
    Json fields = Json::object();
    if (!note.empty()) fields["note"] = note;
    if (start) {
      fields["kind"] = what;
    } else {
      fields["outcome"] = what;
      if (!reason.empty()) fields["reason"] = reason;
      if (discard) fields["discard"] = true;
    }
    const Json r = must(client->request(start ? "episode_start" : "episode_end", fields));
    if (json) {
      std::printf("%s\n", proto::printable_json(r).c_str());
    } else {
      print_episode(r);
    }
    return 0;
  }

  static void print_model(const Json& m) {
    std::printf("units %s  inputs %s  outputs %s  observations %s  input_kind %s  name %s\n",
                text_of(m.value("units", Json())).c_str(), text_of(m.value("inputs", Json())).c_str(),
                text_of(m.value("outputs", Json())).c_str(), text_of(m.value("observations", Json())).c_str(),
                text_of(m.value("input_kind", Json())).c_str(), text_of(m.value("name", Json())).c_str());
  }

  int model(const std::string& action, const std::string& name, bool json) {
    auto client = connect(action == "info" ? Role::monitor : Role::control);
    Json r;
    if (action == "info") {
      r = must(client->request("model_info"));
    } else if (action == "save") {
      r = must(client->request("model_save", name.empty() ? Json::object() : Json{{"name", name}}));
    } else if (action == "load") {
      r = must(client->request("model_load", Json{{"name", name}}));
    } else if (action == "consolidate") {
      // The refit pauses obms's control loop, so obms allows it only in idle;
      // large networks take seconds.
      r = must(client->request("model_consolidate", Json::object(), std::chrono::minutes(2)));
    } else {
      r = must(client->request("model_reset"));
    }
    if (json) {
      std::printf("%s\n", proto::printable_json(r).c_str());
    } else if (action == "save") {
      std::printf("saved %s units to %s\n", text_of(r.value("units", Json())).c_str(),
                  text_of(r.value("path", Json())).c_str());
    } else if (action == "consolidate") {
      std::printf("consolidated %s units over %s samples: rmse %s -> %s (%s ms)\n",
                  text_of(r.value("units", Json())).c_str(), text_of(r.value("samples", Json())).c_str(),
                  text_of(r.value("rmse_before", Json())).c_str(), text_of(r.value("rmse_after", Json())).c_str(),
                  text_of(r.value("duration_ms", Json())).c_str());
    } else {
      print_model(r);
    }
    return 0;
  }

  int session_show(std::uint64_t session, bool json) {
    auto client = connect(Role::monitor);
    const Json r = must(client->request("episode_list", session == 0 ? Json::object() : Json{{"session", session}}));
    if (json) {
      std::printf("%s\n", proto::printable_json(r).c_str());
      return 0;
    }
    const Json episodes = r.value("episodes", Json::array());
    std::printf("session %s: %zu episodes%s\n", text_of(r.value("session", Json())).c_str(), episodes.size(),
                r.value("more", false) ? " (the newest that fit one reply)" : "");
    std::printf("%5s  %-13s  %6s  %9s  %9s  %6s  %-8s  %-9s  %s\n", "id", "kind", "parent", "start", "end", "units",
                "outcome", "reason", "note");
    for (const auto& e : episodes) {
      const Json end = e.value("end_tick", Json());
      const Json units = e.value("units_end", Json()).is_null() ? e.value("units_start", Json()) : e["units_end"];
      std::string outcome = e.value("outcome", Json()).is_null() ? "-" : text_of(e["outcome"]);
      if (e.value("discarded", false)) outcome += "*";
      std::printf("%5s  %-13s  %6s  %9s  %9s  %6s  %-8s  %-9s  %s\n", text_of(e.value("id", Json())).c_str(),
                  text_of(e.value("kind", Json())).c_str(),
                  e.value("parent", Json()).is_null() ? "-" : text_of(e["parent"]).c_str(),
                  text_of(e.value("start_tick", Json())).c_str(), end.is_null() ? "open" : text_of(end).c_str(),
                  text_of(units).c_str(), outcome.c_str(),
                  e.value("reason", std::string()).empty() ? "-" : text_of(e["reason"]).c_str(),
                  text_of(e.value("note", Json(""))).c_str());
    }
    return 0;
  }

  int session(const std::string& action, const std::string& note, bool json) {
    auto client = connect(action == "list" ? Role::monitor : Role::control);
    if (action == "start") {
      const Json r = must(client->request("session_start", note.empty() ? Json::object() : Json{{"note", note}}));
      std::printf("session %s started", text_of(r.value("session", Json())).c_str());
      if (r.contains("ended") && !r["ended"].is_null()) std::printf(" (session %s ended)", text_of(r["ended"]).c_str());
      std::printf("\n");
    } else if (action == "stop") {
      const Json r = must(client->request("session_stop"));
      std::printf("session %s ended\n", text_of(r.value("session", Json())).c_str());
    } else {
      // Pages back from the newest until obms says there are no more (a
      // long-lived robot has thousands of sessions; one reply holds at most
      // a line's worth, PROTOCOL.md 11.1).
      Json r = must(client->request("session_list", Json{{"limit", 1000}}));
      Json all = r.value("sessions", Json::array());
      while (r.value("more", false) && r.contains("next_before") && r["next_before"].is_number_integer()) {
        r = must(client->request("session_list", Json{{"limit", 1000}, {"before", r["next_before"]}}));
        Json older = r.value("sessions", Json::array());
        if (older.empty()) break;
        older.insert(older.end(), all.begin(), all.end());
        all = std::move(older);
      }
      r["sessions"] = std::move(all);
      r.erase("more");
      r.erase("next_before");
      if (json) {
        std::printf("%s\n", proto::printable_json(r).c_str());
        return 0;
      }
      std::printf("%-6s %-24s %-24s %9s %9s  %-20s %s\n", "id", "start_utc", "end_utc", "samples", "learning",
                  "operator", "modes / note");
      const Json sessions = r.value("sessions", Json::array());
      for (const auto& s : sessions) {
        std::string modes;
        for (const auto& m : s.value("modes", Json::array())) modes += (modes.empty() ? "" : ",") + text_of(m);
        const std::string current =
            r.contains("current") && r["current"] == s.value("id", Json()) ? " (recording)" : "";
        std::printf("%-6s %-24s %-24s %9s %9s  %-20s %s  %s%s\n", text_of(s.value("id", Json())).c_str(),
                    text_of(s.value("start_utc", Json())).c_str(), text_of(s.value("end_utc", Json())).c_str(),
                    text_of(s.value("samples", Json())).c_str(), text_of(s.value("learning_samples", Json())).c_str(),
                    text_of(s.value("operator", Json())).c_str(), modes.c_str(),
                    text_of(s.value("note", Json())).c_str(), current.c_str());
      }
    }
    return 0;
  }

  // obms ends a replay when its lease holder goes (PROTOCOL.md 11.2), so rcss
  // stays connected until replay_end; Ctrl-C stops the replay first.
  int replay(std::uint64_t session_id, double rate) {
    auto client = connect(Role::control);
    const Json r = must(client->request("replay", Json{{"session", session_id}, {"rate", rate}}));
    std::fprintf(stderr, "rcss: replaying session %s (%s samples) at rate %s; Ctrl-C stops it\n",
                 text_of(r.value("session", Json())).c_str(), text_of(r.value("samples", Json())).c_str(),
                 text_of(r.value("rate", Json())).c_str());
    auto watch = rcss::SignalWatch::install();
    if (!watch) throw Failure{watch.error()};
    for (;;) {
      if (const int sig = (*watch)->take(); sig == SIGTSTP) {
        (*watch)->suspend_self();
      } else if (sig != 0) {
        (void)client->request("replay_stop");
        client->close();
        watch->reset();
        rcss::reraise(sig);
      }
      auto event = client->next_event(50ms);
      if (!event) {
        if (!client->connected()) {
          auto why = client->disconnect_reason();
          throw Failure{{"disconnected", (why ? why->message : std::string("connection to obms lost")) +
                                             "; the replay ended"}};
        }
        continue;
      }
      const Json& body = event->body;
      if (event->name == "replay_end") {
        const std::string reason = text_of(body.value("reason", Json()));
        std::printf("replay of session %s ended: %s, %s samples played\n", text_of(body.value("session", Json())).c_str(),
                    reason.c_str(), text_of(body.value("played", Json())).c_str());
        if (reason == "finished" || reason == "stopped") return 0;
        throw Failure{{reason == "operator_lost" ? "lease_lost" : "robot_stopped",
                       "the replay ended early: " + reason}};
      }
      if (event->name == "lease_lost") throw Failure{{"lease_lost", "the operator lease was taken; the replay ended"}};
    }
  }

  int retrain(const std::vector<std::uint64_t>& sessions, const std::string& preset,
              const std::vector<std::string>& sets, const std::string& name, bool load, bool json,
              std::optional<bool> consolidate) {
    Json fields{{"sessions", sessions}};
    if (!preset.empty()) fields["preset"] = preset;
    if (!sets.empty()) {
      Json set = Json::object();
      for (const auto& kv : sets) {
        const auto eq = kv.find('=');
        char* end = nullptr;
        const double v = eq == std::string::npos ? 0.0 : std::strtod(kv.c_str() + eq + 1, &end);
        if (eq == std::string::npos || eq == 0 || end == kv.c_str() + eq + 1 || *end != '\0' || !std::isfinite(v)) {
          throw Failure{{"usage", "retrain: --set " + kv + " is not NAME=NUMBER"}};
        }
        set[kv.substr(0, eq)] = v;
      }
      fields["set"] = set;
    }
    if (!name.empty()) fields["name"] = name;
    if (load) fields["load"] = true;
    if (consolidate) fields["consolidate"] = *consolidate;
    auto client = connect(Role::control);
    // Retraining long sessions takes seconds: wait up to ten minutes.
    auto result = client->request("retrain", fields, std::chrono::minutes(10));
    const Json r = must(std::move(result));
    if (json) {
      std::printf("%s\n", proto::printable_json(r).c_str());
    } else {
      std::printf("retrained %s units on %s observations (%s skipped) -> %s%s\n",
                  text_of(r.value("units", Json())).c_str(), text_of(r.value("observations", Json())).c_str(),
                  text_of(r.value("skipped", Json())).c_str(), text_of(r.value("path", Json())).c_str(),
                  r.value("loaded", false) ? " (loaded)" : "");
    }
    return 0;
  }

  struct DriveArgs {
    std::string joystick;
    bool joystick_given = false;
    std::optional<double> left, right, linear, angular, for_s;
    std::string mode = "teleop";
  };

  int drive(const DriveArgs& a) {
    const bool wheels = a.left || a.right;
    const bool body = a.linear || a.angular;
    if (wheels && body) throw Failure{{"usage", "drive: give --left/--right or --linear/--angular, not both"}};
    if (wheels && !(a.left && a.right)) throw Failure{{"usage", "drive: --left and --right go together"}};
    if ((wheels || body) && !a.for_s) throw Failure{{"usage", "drive: a scripted drive needs --for SECONDS"}};
    if (a.for_s && !(wheels || body)) throw Failure{{"usage", "drive: --for needs --left/--right or --linear/--angular"}};
    if ((wheels || body) && a.joystick_given) throw Failure{{"usage", "drive: --joystick and a scripted drive exclude each other"}};
    if (a.for_s && !(*a.for_s > 0.0 && *a.for_s <= 86400.0)) {
      throw Failure{{"usage", "drive: --for " + std::to_string(*a.for_s) + " must be in (0, 86400] seconds"}};
    }
    for (const auto& v : {a.left, a.right, a.linear, a.angular}) {
      if (v && !std::isfinite(*v)) throw Failure{{"usage", "drive: speeds must be finite numbers"}};
    }

    // Signals are caught before the terminal enters raw mode, so there is no
    // moment in which a signal could end rcss with the terminal left raw.
    auto watch = rcss::SignalWatch::install();
    if (!watch) throw Failure{watch.error()};
    // Open the input first: a missing joystick or terminal must not take the
    // lease, and keys typed while connecting are dropped, not replayed.
    std::optional<rcss::JoystickReader> joystick;
    std::optional<rcss::EvdevReader> evdev;
    std::unique_ptr<rcss::RawTerminal> raw_terminal;
    if (a.joystick_given) {
      const std::string path = a.joystick.empty() ? config_.joystick.device : a.joystick;
      if (rcss::choose_joystick_api(path, config_.joystick.api) == rcss::JoystickApi::evdev) {
        auto r = rcss::EvdevReader::open(path, config_.joystick.evdev_options);
        if (!r) throw Failure{r.error()};
        evdev.emplace(std::move(*r));
      } else {
        auto r = rcss::JoystickReader::open(path);
        if (!r) throw Failure{r.error()};
        joystick.emplace(std::move(*r));
      }
    } else if (!(wheels || body)) {
      if (::isatty(STDIN_FILENO) == 0) {
        throw Failure{{"terminal", "drive: keyboard teleoperation needs a terminal on stdin "
                                   "(use --joystick, or --left/--right/--for in scripts)"}};
      }
      auto term = rcss::RawTerminal::enter(STDIN_FILENO);
      if (!term) throw Failure{term.error()};
      raw_terminal = std::move(*term);
    }

    auto client = connect(Role::control);
    const rcss::TeleopConfig teleop = rcss::teleop_for_robot(config_.teleop, client->welcome());
    if (!client->welcome().takes_drive(a.mode)) {
      throw Failure{{"bad_mode", "drive --mode " + a.mode + ": obms does not take drive commands in that mode (welcome.drive_modes)"}};
    }
    const Json status = must(client->request("status"));
    if (status.value("mode", std::string()) != a.mode) (void)must(client->set_mode(a.mode));

    std::unique_ptr<rcss::CommandSource> source;
    if (wheels || body) {
      rcss::WheelCommand c{a.left.value_or(0.0), a.right.value_or(0.0)};
      if (body) c = rcss::twist_to_wheels({a.linear.value_or(0.0), a.angular.value_or(0.0)}, teleop.geometry);
      source = std::make_unique<rcss::ScriptedSource>(c, common::from_seconds(*a.for_s));
    } else if (joystick) {
      source = std::make_unique<rcss::JoystickSource>(std::move(*joystick), config_.joystick.binding, teleop);
    } else if (evdev) {
      source = std::make_unique<rcss::EvdevSource>(std::move(*evdev), config_.joystick.evdev, teleop);
    } else {
      source = rcss::KeyboardSource::open(std::move(raw_terminal), stdout, teleop, config_.keyboard);
    }

    rcss::ClientDriveLink link(*client);
    common::SteadyClock clock;
    rcss::DriveLoopSettings settings;
    settings.schedule.resend_period = common::from_seconds(1.0 / config_.resend_hz);
    const rcss::DriveOutcome outcome = rcss::run_drive(*source, link, clock, settings, watch->get());
    source.reset();  // the terminal is restored before anything is printed
    client->close();
    watch->reset();
    if (outcome.signal != 0) rcss::reraise(outcome.signal);
    if (outcome.error) throw Failure{*outcome.error};
    std::fprintf(stderr, "rcss: drive ended: %llu commands sent, stop sent\n",
                 static_cast<unsigned long long>(outcome.commands_sent));
    return 0;
  }

  // One terminal for the whole procedure; the lease is held until q, so the
  // open episode is never paused by obms returning to idle.
  int teach(const std::string& world, const std::string& model_name, bool joystick_given,
            const std::string& joystick_path, const std::string& buttons) {
    rcss::TeachOptions o;
    if (!buttons.empty() && !joystick_given) {
      throw Failure{{"usage", "teach --buttons: only with --joystick (the buttons are the joystick's)"}};
    }
    if (!world.empty()) {
      auto starts = rcss::read_world_starts(world);
      if (!starts) throw Failure{starts.error()};
      o.starts = std::move(*starts);
    }
    o.model_name = model_name;
    if (::isatty(STDIN_FILENO) == 0) {
      throw Failure{{"terminal", "teach: needs a terminal on stdin (the keys drive the procedure)"}};
    }
    auto watch = rcss::SignalWatch::install();
    if (!watch) throw Failure{watch.error()};
    // The joystick opens before the lease is taken, as for drive.
    std::optional<rcss::JoystickReader> joystick;
    std::optional<rcss::EvdevReader> evdev;
    const std::string js_path = joystick_path.empty() ? config_.joystick.device : joystick_path;
    rcss::TeachButtons teach_buttons;
    if (joystick_given) {
      // The buttons before the device opens (a FIFO's open waits for its
      // writer): the config's over the defaults (checked when read), then
      // --buttons over those.
      const bool use_evdev = rcss::choose_joystick_api(js_path, config_.joystick.api) == rcss::JoystickApi::evdev;
      const std::size_t deadman =
          use_evdev ? config_.joystick.evdev.deadman_button : config_.joystick.binding.deadman_button;
      const std::size_t max_button = use_evdev ? 767 : 255;  // KEY_MAX; the js API's button numbers
      auto configured = rcss::apply_teach_buttons(
          use_evdev ? config_.joystick.evdev_teach_buttons : config_.joystick.teach_buttons,
          use_evdev ? rcss::default_evdev_teach_buttons() : rcss::default_js_teach_buttons(), max_button, deadman);
      if (!configured) throw Failure{configured.error()};
      auto chosen = rcss::apply_teach_buttons(buttons, std::move(*configured), max_button, deadman);
      if (!chosen) throw Failure{{"usage", "teach --buttons: " + chosen.error().message}};
      teach_buttons = std::move(*chosen);
      if (use_evdev) {
        auto r = rcss::EvdevReader::open(js_path, config_.joystick.evdev_options);
        if (!r) throw Failure{r.error()};
        evdev.emplace(std::move(*r));
      } else {
        auto r = rcss::JoystickReader::open(js_path);
        if (!r) throw Failure{r.error()};
        joystick.emplace(std::move(*r));
      }
    }
    auto term = rcss::RawTerminal::enter(STDIN_FILENO);
    if (!term) throw Failure{term.error()};
    auto client = connect(Role::control);
    o.teleop = rcss::teleop_for_robot(config_.teleop, client->welcome());
    if (o.starts.empty()) {
      // Without --world, the simulator's starts as obms tells them (welcome.world_starts).
      for (const auto& s : client->welcome().world_starts) o.starts.push_back(proto::PlanarPose{s[0], s[1], s[2]});
    }
    std::unique_ptr<rcss::JoystickSource> js_source;
    std::unique_ptr<rcss::EvdevSource> ev_source;
    if (joystick) {
      js_source = std::make_unique<rcss::JoystickSource>(std::move(*joystick), config_.joystick.binding, o.teleop);
      o.stick = js_source.get();
      o.take_presses = [s = js_source.get()] { return s->take_presses(); };
      o.buttons = std::move(teach_buttons);
    } else if (evdev) {
      ev_source = std::make_unique<rcss::EvdevSource>(std::move(*evdev), config_.joystick.evdev, o.teleop);
      o.stick = ev_source.get();
      o.take_presses = [s = ev_source.get()] { return s->take_presses(); };
      o.buttons = std::move(teach_buttons);
    }
    o.keys = config_.keyboard;
    o.schedule.resend_period = common::from_seconds(1.0 / config_.resend_hz);
    const rcss::TeachOutcome r = rcss::run_teach(*client, **term, stdout, watch->get(), o);
    term->reset();  // the terminal is restored before anything is printed
    client->close();
    std::printf("\nrcss teach ended: %s\n", rcss::counts_text(r.counts, r.units).c_str());
    if (r.open_episode) {
      std::printf("episode %llu is still open (obms paused it in idle): rcss teach again, or rcss episode end\n",
                  static_cast<unsigned long long>(*r.open_episode));
    }
    std::fflush(stdout);
    watch->reset();
    if (r.signal != 0) rcss::reraise(r.signal);
    if (r.error) throw Failure{*r.error};
    return 0;
  }

  int monitor(bool json, std::optional<std::uint64_t> count, std::optional<double> rate) {
    rcss::MonitorOptions o;
    o.link = link_settings(Role::monitor);
    o.json = json;
    o.count = count;
    o.telemetry_hz = rate.value_or(config_.monitor.telemetry_hz);
    if (!(o.telemetry_hz > 0.0 && o.telemetry_hz <= 1000.0)) {
      throw Failure{{"usage", "monitor: --rate must be in (0, 1000] Hz"}};
    }
    o.reconnect_initial_s = config_.monitor.reconnect_initial_s;
    o.reconnect_max_s = config_.monitor.reconnect_max_s;
    // The view reads keys (e: estop) when a person sits at it.
    if (!json && ::isatty(STDIN_FILENO) != 0) o.keys_fd = STDIN_FILENO;
    int sig = 0;
    auto r = rcss::run_monitor(o, env_, stdout, sig);
    if (sig != 0) rcss::reraise(sig);
    if (!r) throw Failure{r.error()};
    return 0;
  }

 private:
  rcss::EnvLookup env_;
  Globals globals_;
  rcss::RcssConfig config_;
};

int run(int argc, char** argv) {
  CLI::App cli{"rcss: remote control and supervision of an obms robot"};
  cli.set_version_flag("--version", common::version_line("rcss"));
  cli.require_subcommand(1);
  Globals g;
  cli.add_option("--connect", g.connect, "obms address HOST:PORT (config: connect, env RCSS_CONNECT)");
  cli.add_option("--token-file", g.token_file, "token file for the role (config: token_file, env RCSS_TOKEN_FILE)");
  cli.add_option("--role", g.role, "control or monitor (config: role, env RCSS_ROLE; default: by subcommand)")
      ->check(CLI::IsMember({"control", "monitor"}));
  cli.add_option("--config", g.config_path, "config file (default ~/.config/rcss/rcss.toml, env RCSS_CONFIG)");
  cli.add_option("--name", g.name, "name shown to others (default rcss:USER@HOST)");
  cli.add_flag("--takeover", g.takeover, "take the operator lease from its holder, if obms allows it");
  cli.add_option("--timeout", g.timeout_s, "connect and request timeout [s] (default 5)");

  bool status_json = false;
  auto* status = cli.add_subcommand("status", "print the daemon's status");
  status->add_flag("--json", status_json, "print the status object as JSON");

  std::string mode_name;
  std::optional<double> hold_s;
  auto* mode = cli.add_subcommand("mode", "set the mode; teleop/autonomous hold the lease until Ctrl-C or --hold");
  mode->add_option("MODE", mode_name, "a mode the daemon knows (welcome.modes: idle, teleop, autonomous, ...)")->required();
  mode->add_option("--hold", hold_s, "hold a moving mode this many seconds, then return to idle")
      ->check(CLI::Range(0.0, 86400.0));

  std::string learn_state;
  auto* learn = cli.add_subcommand("learn", "switch learning on or off");
  learn->add_option("STATE", learn_state, "on or off")->required()->check(CLI::IsMember({"on", "off"}));

  auto* estop = cli.add_subcommand("estop", "emergency stop (latched until reset)");
  auto* reset = cli.add_subcommand("reset", "clear an emergency stop or fault: back to idle");

  App::DriveArgs d;
  auto* drive = cli.add_subcommand("drive", "drive: keyboard by default, --joystick, or scripted --for");
  auto* js_opt = drive->add_option("--joystick", d.joystick, "joystick device, /dev/input/jsN or /dev/input/eventN (evdev) (default: config joystick.device)")
                     ->expected(0, 1);
  drive->add_option("--left", d.left, "scripted: left wheel [rad/s]");
  drive->add_option("--right", d.right, "scripted: right wheel [rad/s]");
  drive->add_option("--linear", d.linear, "scripted: forward velocity [m/s]");
  drive->add_option("--angular", d.angular, "scripted: turn rate [rad/s], counter-clockwise positive");
  drive->add_option("--for", d.for_s, "scripted: duration [s], then stop");
  drive->add_option("--mode", d.mode, "mode to drive in, one of welcome.drive_modes: teleop (default), autonomous (intervention), ...");

  std::string teach_world;
  std::string teach_model;
  auto* teach = cli.add_subcommand("teach", "one terminal for the teaching procedure: episodes, drive, counts");
  teach->add_option("--world", teach_world,
                    "the simulator's world file: p places the robot at its starts in turn (default: the starts obms "
                    "tells in welcome.world_starts; needed only with an obms too old to tell them)");
  teach->add_option("--model", teach_model, "model file name for m (default: obms's model.json)");
  std::string teach_joystick;
  auto* teach_js = teach->add_option("--joystick", teach_joystick,
                                     "drive with a joystick (deadman rules of rcss drive) and use its buttons "
                                     "(default: config joystick.device)")
                       ->expected(0, 1);
  std::string teach_buttons;
  teach->add_option("--buttons", teach_buttons,
                    "with --joystick: reassign buttons, ACTION=BUTTON[,...] over the config's ([joystick] "
                    "teach_buttons, or [joystick.evdev] for evdev codes); ACTION one of success, failure, discard, "
                    "demonstration, trial, reset, place, consolidate, save, estop, clear, help; BUTTON a number or none");
  teach->footer(std::string("Keys: ") + rcss::teach_keys_help() +
                "\nJoystick buttons (--joystick), defaults: js API " + rcss::teach_buttons_text(rcss::default_js_teach_buttons()) +
                " (xpad: 0 A, 1 B, 2 X, 3 Y, 5 right shoulder, 6 back, 7 start; 4, the left shoulder, is the deadman); "
                "evdev " + rcss::teach_buttons_text(rcss::default_evdev_teach_buttons()) +
                " (BTN_SOUTH 304 ... BTN_START 315; BTN_TL 310 is the deadman).");

  bool monitor_json = false;
  std::optional<std::uint64_t> count;
  std::optional<double> rate;
  auto* monitor = cli.add_subcommand("monitor", "live view of the robot (reconnects when the link drops)");
  monitor->add_flag("--json", monitor_json, "print telemetry as NDJSON instead of the view");
  monitor->add_option("--count", count, "stop after N telemetry messages")->check(CLI::PositiveNumber);
  monitor->add_option("--rate", rate, "telemetry rate [Hz] (config: monitor.telemetry_hz)");
  std::string monitor_broker;
  std::string monitor_robot;
  rcss::BrokerOptions monitor_broker_options;
  monitor->add_option("--broker", monitor_broker, "watch through an MQTT broker HOST:PORT instead (proto/MQTT.md; with --robot)");
  monitor->add_option("--robot", monitor_robot, "the robot's name on the broker");
  monitor->add_option("--prefix", monitor_broker_options.topic_prefix, "topic prefix (default obms)");
  monitor->add_option("--username", monitor_broker_options.username, "broker user name");
  monitor->add_option("--password-file", monitor_broker_options.password_file, "file holding the broker password (mode 600)");
  monitor->add_option("--tls-ca", monitor_broker_options.tls_ca_file, "CA file: connect with TLS");
  monitor->add_option("--tls-cert", monitor_broker_options.tls_cert_file, "client certificate (with --tls-key)");
  monitor->add_option("--tls-key", monitor_broker_options.tls_key_file, "client key");

  std::string model_name;
  bool model_json = false;
  auto* model = cli.add_subcommand("model", "the learned network: save, load, reset, info");
  model->require_subcommand(1);
  auto* model_save = model->add_subcommand("save", "save the network in the daemon's model directory");
  model_save->add_option("NAME", model_name, "file name (default model.json)");
  auto* model_load = model->add_subcommand("load", "load a saved network (idle or teleop)");
  model_load->add_option("NAME", model_name, "file name")->required();
  auto* model_reset = model->add_subcommand("reset", "forget the network (idle or teleop)");
  auto* model_info = model->add_subcommand("info", "print the network's size");
  auto* model_consolidate = model->add_subcommand(
      "consolidate", "refit the output layer over the kept samples (teach preset; idle only)");
  for (auto* sub : {model_save, model_load, model_reset, model_info, model_consolidate}) {
    sub->add_flag("--json", model_json, "print JSON");
  }

  std::string session_note;
  bool session_json = false;
  auto* odometry = cli.add_subcommand("odometry", "the daemon's pose estimate (telemetry pose)");
  odometry->require_subcommand(1);
  auto* odometry_reset = odometry->add_subcommand("reset", "set the pose estimate (default: the origin, heading 0)");
  double odo_x_m = 0.0;
  double odo_y_m = 0.0;
  double odo_heading_deg = 0.0;
  odometry_reset->add_option("--x", odo_x_m, "[m] world x")->check(CLI::Range(-1e6, 1e6));
  odometry_reset->add_option("--y", odo_y_m, "[m] world y")->check(CLI::Range(-1e6, 1e6));
  odometry_reset->add_option("--heading-deg", odo_heading_deg, "[deg] 0 along +x, counter-clockwise positive")
      ->check(CLI::Range(-1e6, 1e6));

  auto* sim = cli.add_subcommand("sim", "the simulated robot (obms on the simulator only)");
  sim->require_subcommand(1);
  auto* sim_place = sim->add_subcommand("place", "put the robot at a pose (idle, or estop: lifts it free after a bump)");
  double place_x_m = 0.0;
  double place_y_m = 0.0;
  double place_heading_deg = 0.0;
  bool place_reset = false;
  sim_place->add_option("--x", place_x_m, "[m] world x")->required()->check(CLI::Range(-1e6, 1e6));
  sim_place->add_option("--y", place_y_m, "[m] world y")->required()->check(CLI::Range(-1e6, 1e6));
  sim_place->add_option("--heading-deg", place_heading_deg, "[deg] 0 along +x, counter-clockwise positive")
      ->check(CLI::Range(-1e6, 1e6));
  sim_place->add_flag("--reset", place_reset, "then clear the emergency stop (rcss reset)");

  auto* episode = cli.add_subcommand("episode", "episodes of the teaching procedure (PROTOCOL.md section 7.2)");
  episode->require_subcommand(1);
  std::string episode_what;
  std::string episode_reason;
  std::string episode_note;
  bool episode_discard = false;
  bool episode_json = false;
  auto* episode_start = episode->add_subcommand("start", "start a demonstration, trial or reset");
  episode_start->add_option("KIND", episode_what, "demonstration, trial or reset")
      ->required()
      ->check(CLI::IsMember({"demonstration", "trial", "reset"}));
  episode_start->add_option("--note", episode_note, "a note stored with the episode");
  episode_start->add_flag("--json", episode_json, "print the reply as JSON");
  auto* episode_end = episode->add_subcommand("end", "end the open episode (the robot stops)");
  episode_end->add_option("OUTCOME", episode_what, "success, failure or aborted")
      ->required()
      ->check(CLI::IsMember({"success", "failure", "aborted"}));
  episode_end->add_option("--reason", episode_reason, "why, in a word (default: operator)");
  episode_end->add_option("--note", episode_note, "a note stored with the episode");
  episode_end->add_flag("--discard", episode_discard,
                        "undo what it taught: the network returns to its state at the episode's start");
  episode_end->add_flag("--json", episode_json, "print the reply as JSON");

  auto* session = cli.add_subcommand("session", "recorded sessions: start, stop, list (obms with a database)");
  session->require_subcommand(1);
  auto* session_start = session->add_subcommand("start", "start recording a new session (ends the open one)");
  session_start->add_option("--note", session_note, "a note stored with the session");
  auto* session_stop = session->add_subcommand("stop", "end the open session");
  auto* session_list = session->add_subcommand("list", "list the recorded sessions");
  session_list->add_flag("--json", session_json, "print the list as JSON");
  std::uint64_t show_session = 0;
  auto* session_show = session->add_subcommand("show", "list a session's episodes (default: the one being recorded)");
  session_show->add_option("SESSION", show_session, "session id (rcss session list)");
  session_show->add_flag("--json", session_json, "print the reply as JSON");

  std::uint64_t replay_session = 0;
  double replay_rate = 1.0;
  auto* replay = cli.add_subcommand("replay", "show a recorded session to every client as if live; waits for its end");
  replay->add_option("SESSION", replay_session, "session id (rcss session list)")->required();
  replay->add_option("--rate", replay_rate, "speed factor: 1 real time, 0 as fast as possible (default 1)")
      ->check(CLI::Range(0.0, 1000.0));

  std::vector<std::uint64_t> retrain_sessions;
  std::string retrain_preset;
  std::vector<std::string> retrain_sets;
  std::string retrain_name;
  bool retrain_load = false;
  bool retrain_json = false;
  auto* retrain = cli.add_subcommand("retrain", "train a network from recorded sessions (in the daemon)");
  retrain->add_option("SESSIONS", retrain_sessions, "session ids, in training order")->required();
  retrain->add_option("--preset", retrain_preset,
                      "paper, platt or teach (default: the recorded parameters; teach when only --set is given)")
      ->check(CLI::IsMember({"paper", "platt", "teach"}));
  std::optional<bool> retrain_consolidate;
  retrain->add_flag("--consolidate,!--no-consolidate", retrain_consolidate,
                    "refit the output layer at the end (default: on when --preset/--set keep samples)");
  retrain->add_option("--set", retrain_sets, "learner parameter NAME=NUMBER (repeatable)");
  retrain->add_option("--name", retrain_name, "model file name (default retrain-<first id>.json)");
  retrain->add_flag("--load", retrain_load, "load the result as the live network (idle only)");
  retrain->add_flag("--json", retrain_json, "print the result as JSON");

  auto* fleet = cli.add_subcommand("fleet", "every robot publishing to an MQTT broker (proto/MQTT.md): mode, units, operator, last seen");
  std::string fleet_broker = "127.0.0.1:1883";
  bool fleet_json = false;
  double fleet_wait_s = 1.0;
  rcss::BrokerOptions broker;
  fleet->add_option("--broker", fleet_broker, "the broker, HOST:PORT (default 127.0.0.1:1883)");
  fleet->add_flag("--json", fleet_json, "print the robots' status messages as a JSON array");
  fleet->add_option("--wait", fleet_wait_s, "seconds to collect status messages")->check(CLI::Range(0.1, 60.0));
  fleet->add_option("--prefix", broker.topic_prefix, "topic prefix (default obms)");
  fleet->add_option("--username", broker.username, "broker user name");
  fleet->add_option("--password-file", broker.password_file, "file holding the broker password (mode 600)");
  fleet->add_option("--tls-ca", broker.tls_ca_file, "CA file: connect with TLS");
  fleet->add_option("--tls-cert", broker.tls_cert_file, "client certificate (with --tls-key)");
  fleet->add_option("--tls-key", broker.tls_key_file, "client key");

  try {
    cli.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << cli.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << cli.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::CallForVersion& v) {
    std::cout << v.what() << "\n";
    return 0;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "rcss: %s (see rcss --help)\n", e.what());
    return rcss::to_int(ExitCode::usage);
  }
  d.joystick_given = js_opt->count() > 0;

  // HOST:PORT of a broker; false (and the message printed) when malformed.
  auto parse_broker = [](const std::string& text, rcss::BrokerOptions& out) {
    const auto colon = text.rfind(':');
    const char* port_text = colon == std::string::npos ? "" : text.c_str() + colon + 1;
    char* end = nullptr;
    const long port = std::strtol(port_text, &end, 10);
    if (colon == std::string::npos || colon == 0 || end == port_text || *end != '\0' || port < 1 || port > 65535) {
      std::fprintf(stderr, "rcss: --broker '%s': expected HOST:PORT\n", text.c_str());
      return false;
    }
    out.host = text.substr(0, colon);
    out.port = static_cast<std::uint16_t>(port);
    return true;
  };
  if (*monitor && !monitor_broker.empty()) {
    if (monitor_robot.empty()) {
      std::fprintf(stderr, "rcss: monitor --broker needs --robot NAME (rcss fleet lists them)\n");
      return rcss::to_int(ExitCode::usage);
    }
    if (!parse_broker(monitor_broker, monitor_broker_options)) return rcss::to_int(ExitCode::usage);
    if (monitor_robot.find_first_of("/+#") != std::string::npos) {
      std::fprintf(stderr, "rcss: --robot '%s': a robot name has no '/', '+' or '#'\n", monitor_robot.c_str());
      return rcss::to_int(ExitCode::usage);
    }
    int sig = 0;
    auto r = rcss::run_broker_monitor(monitor_broker_options, monitor_robot, monitor_json, count, stdout, sig);
    if (!r) return report(r.error());
    return sig != 0 ? 128 + sig : 0;
  }
  if (*fleet) {
    if (!parse_broker(fleet_broker, broker)) return rcss::to_int(ExitCode::usage);
    auto robots = rcss::read_fleet(broker, fleet_wait_s);
    if (!robots) return report(robots.error());
    if (fleet_json) {
      proto::Json all = proto::Json::array();
      for (const auto& r : *robots) {
        proto::Json s = r.status;
        s["name"] = r.name;
        s["seen_ago_s"] = r.seen_ago_s >= 0 ? proto::Json(r.seen_ago_s) : proto::Json();
        all.push_back(std::move(s));
      }
      std::printf("%s\n", proto::printable_json(all).c_str());
    } else {
      std::fputs(rcss::fleet_table(*robots).c_str(), stdout);
    }
    return 0;
  }

  App app(rcss::process_env());
  try {
    app.resolve(g);
    if (*status) return app.status(status_json);
    if (*mode) return app.mode(mode_name, hold_s);
    if (*learn) return app.learn(learn_state == "on");
    if (*estop) return app.estop();
    if (*reset) return app.reset();
    if (*drive) return app.drive(d);
    if (*teach) return app.teach(teach_world, teach_model, teach_js->count() > 0, teach_joystick, teach_buttons);
    if (*monitor) return app.monitor(monitor_json, count, rate);
    if (*session_show) return app.session_show(show_session, session_json);
    if (*session) {
      const std::string action = *session_start ? "start" : *session_stop ? "stop" : "list";
      return app.session(action, session_note, session_json);
    }
    if (*odometry_reset) return app.odometry_reset(odo_x_m, odo_y_m, odo_heading_deg);
    if (*sim_place) return app.sim_place(place_x_m, place_y_m, place_heading_deg, place_reset);
    if (*episode) {
      return app.episode(static_cast<bool>(*episode_start), episode_what, episode_reason, episode_note, episode_discard,
                         episode_json);
    }
    if (*replay) return app.replay(replay_session, replay_rate);
    if (*retrain) {
      return app.retrain(retrain_sessions, retrain_preset, retrain_sets, retrain_name, retrain_load, retrain_json,
                         retrain_consolidate);
    }
    if (*model) {
      const std::string action = *model_save          ? "save"
                                 : *model_load        ? "load"
                                 : *model_reset       ? "reset"
                                 : *model_consolidate ? "consolidate"
                                                      : "info";
      return app.model(action, model_name, model_json);
    }
  } catch (const Failure& f) {
    return report(f.error);
  }
  return rcss::to_int(ExitCode::usage);
}

}  // namespace

int main(int argc, char** argv) {
  // A closed pipe on stdout (rcss monitor --json | head) must not kill the
  // process before it stops the robot; writes just fail.
  std::signal(SIGPIPE, SIG_IGN);
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rcss: internal error: %s\n", e.what());
    return rcss::to_int(ExitCode::internal);
  }
}
