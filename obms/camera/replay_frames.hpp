#pragma once
// The camera frames of a replayed session (issue 30, PROTOCOL.md section
// 11.2): while telemetry carries a `replay` object, each tick asks the
// session's camera_frames (SCHEMA.md) for the newest frame captured up to
// the shown sample's recorded time and not shown yet, so watchers of
// /obms/camera see what the robot saw, paced like the samples (at the
// replay's rate). Runs on the watchers' thread with its own read-only
// connection (WAL: it never blocks the writer); one indexed lookup per tick.

#include <memory>
#include <optional>
#include <string>

#include "proto/messages.hpp"
#include "store/reader.hpp"

namespace obms {

class ReplayFrames {
 public:
  /// `db_path`: the file the replays come from (the daemon's store).
  explicit ReplayFrames(std::string db_path) : path_(std::move(db_path)) {}

  /// One tick's telemetry: the frame to show now, if a replay is running
  /// and a new recorded frame is due. A read error is logged once per
  /// replay and shows no frames (the replay itself goes on).
  [[nodiscard]] std::optional<store::FrameRecord> on_tick(const proto::Telemetry& t);
  /// Whether the last tick was a replay (live frames are held back meanwhile).
  [[nodiscard]] bool active() const noexcept { return session_ != 0; }
  /// Frames served since construction.
  [[nodiscard]] std::uint64_t served() const noexcept { return served_; }

 private:
  std::string path_;
  std::optional<store::Reader> reader_;
  std::uint64_t session_ = 0;              // 0 = no replay running
  common::Duration shown_t_{0};            // capture time of the last frame served
  bool any_shown_ = false;
  bool failed_ = false;                    // this replay's reads failed (logged once)
  std::uint64_t served_ = 0;
};

}  // namespace obms
