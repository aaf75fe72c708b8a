#include "obms/camera/replay_frames.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <limits>

namespace obms {

std::optional<store::FrameRecord> ReplayFrames::on_tick(const proto::Telemetry& t) {
  if (!t.replay) {
    session_ = 0;
    reader_.reset();  // the file is not held open between replays
    return std::nullopt;
  }
  if (t.replay->session != session_) {
    session_ = t.replay->session;
    any_shown_ = false;
    failed_ = false;
    reader_.reset();
    auto r = store::Reader::open(path_);
    if (!r) {
      spdlog::warn("replay of session {}: no camera frames: {}", session_, r.error().message);
      failed_ = true;
      return std::nullopt;
    }
    reader_.emplace(std::move(*r));
  }
  if (failed_ || !reader_) return std::nullopt;
  const auto upto = common::Duration(std::llround(t.replay->t_s * 1e9));
  const auto after = any_shown_ ? shown_t_ : common::Duration(std::numeric_limits<std::int64_t>::min());
  auto row = reader_->newest_frame(static_cast<store::SessionId>(session_), after, upto);
  if (!row) {
    spdlog::warn("replay of session {}: no camera frames: {}", session_, row.error().message);
    failed_ = true;
    return std::nullopt;
  }
  if (!row->has_value()) return std::nullopt;
  shown_t_ = (*row)->frame.capture_t;
  any_shown_ = true;
  ++served_;
  return std::move((*row)->frame);
}

}  // namespace obms
