#include "store/replay.hpp"

#include <cmath>

namespace store {

common::Result<Replayer> Replayer::open(const std::string& path, SessionId id, double rate) {
  if (!(rate >= 0.0) || !std::isfinite(rate)) {
    return common::fail("bad_rate", "replay rate " + std::to_string(rate) +
                                        " is invalid: use a positive factor (1 = real time) or 0 (as fast as possible)");
  }
  auto reader = Reader::open(path);
  if (!reader) return std::move(reader).error();
  auto info = reader->session(id);
  if (!info) return std::move(info).error();
  auto cursor = reader->samples(id);
  if (!cursor) return std::move(cursor).error();
  Replayer r(std::move(info).value(), std::move(cursor).value(), rate);
  if (auto f = r.fetch(); !f) return std::move(f).error();
  if (r.pending_) r.first_t_ = r.pending_->frame.t;
  return r;
}

common::Result<void> Replayer::fetch() {
  if (exhausted_) return {};
  Sample s;
  auto more = cursor_.next(s);
  if (!more) return std::move(more).error();
  if (*more) {
    pending_ = s;
  } else {
    pending_.reset();
    exhausted_ = true;
  }
  return {};
}

std::optional<common::Duration> Replayer::next_due() const noexcept {
  if (!pending_ || !origin_ || rate_ == 0.0) return std::nullopt;
  const double offset_s = common::to_seconds(pending_->frame.t - first_t_) / rate_;
  return *origin_ + common::from_seconds(offset_s);
}

common::Result<ReplayPoll> Replayer::poll(common::Duration now, Sample& out) {
  if (!origin_) origin_ = now;
  if (!pending_) return ReplayPoll::finished;
  if (rate_ > 0.0) {
    if (const auto due = next_due(); due && *due > now) return ReplayPoll::not_yet;
  }
  out = *pending_;
  ++played_;
  if (auto f = fetch(); !f) return std::move(f).error();
  return ReplayPoll::sample;
}

}  // namespace store
