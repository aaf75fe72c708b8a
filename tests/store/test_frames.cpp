// Camera frames in the store (schema 6, issue 30): recorded by the writer
// into camera_frames with their capture time, tick, size, format and
// pinhole; read back in capture order and by replay time; and the disk
// budget: the first frame that would pass it is refused, and so is every
// later one, while samples and events go on being recorded.

#include <gtest/gtest.h>

#include "store/reader.hpp"
#include "store/store.hpp"
#include "support.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using obms_test::TempDir;

std::shared_ptr<store::FrameRecord> make_frame(std::int64_t t_ms, std::size_t bytes) {
  auto f = std::make_shared<store::FrameRecord>();
  f->tick = static_cast<std::uint64_t>(t_ms / 10);
  f->capture_t = common::Duration(t_ms * 1'000'000);
  f->width = 320;
  f->height = 240;
  f->intrinsics = std::array<double, 4>{277.1, 277.1, 160.0, 120.0};
  // Not text: the bytes of a JPEG (0xFF 0xD8 ...) with a NUL inside.
  f->data.assign(bytes, '\0');
  for (std::size_t i = 0; i < bytes; ++i) f->data[i] = static_cast<char>((i * 37 + static_cast<std::size_t>(t_ms)) & 0xff);
  f->data[0] = static_cast<char>(0xff);
  f->data[1] = static_cast<char>(0xd8);
  return f;
}

TEST(Frames, AreRecordedAndReadBackInCaptureOrder) {
  TempDir dir;
  const std::string path = dir.file("frames.db");
  std::vector<std::shared_ptr<store::FrameRecord>> sent;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    EXPECT_EQ((*s)->offer_frame(make_frame(0, 100)), store::FrameOffer::no_session);
    ASSERT_TRUE((*s)->start_session({}).ok());
    for (int i = 0; i < 5; ++i) {
      sent.push_back(make_frame(100 * i + 5, 1000 + static_cast<std::size_t>(i)));
      ASSERT_TRUE((*s)->offer(store_test::make_sample(static_cast<std::uint64_t>(i))));
      EXPECT_EQ((*s)->offer_frame(sent.back()), store::FrameOffer::queued);
    }
    ASSERT_TRUE((*s)->flush().ok());
    const auto st = (*s)->stats();
    EXPECT_EQ(st.frames_offered, 5u);
    EXPECT_EQ(st.frames_committed, 5u);
    EXPECT_EQ(st.frame_bytes, 5010u);
  }
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok()) << r.error().message;
  auto rows = r->frames(1);
  ASSERT_TRUE(rows.ok()) << rows.error().message;
  ASSERT_EQ(rows->size(), 5u);
  for (std::size_t i = 0; i < rows->size(); ++i) {
    const store::FrameRecord& got = (*rows)[i].frame;
    EXPECT_EQ((*rows)[i].seq, static_cast<std::int64_t>(i + 1));
    EXPECT_EQ(got.capture_t, sent[i]->capture_t);
    EXPECT_EQ(got.tick, sent[i]->tick);
    EXPECT_EQ(got.width, 320u);
    EXPECT_EQ(got.height, 240u);
    EXPECT_EQ(got.format, "jpeg");
    EXPECT_EQ(got.data, sent[i]->data) << "frame " << i;
  }
  // The newest frame up to a replay's time, after the one shown before.
  auto at = r->newest_frame(1, common::Duration(-1), common::Duration(250'000'000));
  ASSERT_TRUE(at.ok() && at->has_value());
  EXPECT_EQ((*at)->seq, 3);  // captured at 205 ms
  auto none = r->newest_frame(1, common::Duration(205'000'000), common::Duration(250'000'000));
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
}

TEST(Frames, TheBudgetStopsFramesButNotSamples) {
  TempDir dir;
  const std::string path = dir.file("budget.db");
  store::StoreOptions options;
  options.frame_budget_bytes = 3500;  // three frames of 1000 bytes fit, the fourth does not
  {
    auto s = store::Store::open(path, options);
    ASSERT_TRUE(s.ok()) << s.error().message;
    ASSERT_TRUE((*s)->start_session({}).ok());
    std::vector<store::FrameOffer> offers;
    for (int i = 0; i < 6; ++i) {
      ASSERT_TRUE((*s)->offer(store_test::make_sample(static_cast<std::uint64_t>(i))));
      // The fifth is smaller and would fit: still refused (no holes in the recording).
      offers.push_back((*s)->offer_frame(make_frame(100 * i, i == 4 ? 100 : 1000)));
    }
    EXPECT_EQ(offers, (std::vector<store::FrameOffer>{store::FrameOffer::queued, store::FrameOffer::queued,
                                                      store::FrameOffer::queued, store::FrameOffer::budget,
                                                      store::FrameOffer::budget, store::FrameOffer::budget}));
    ASSERT_TRUE((*s)->log_event({"note", common::Duration(1), 5, "{}"}));
    ASSERT_TRUE((*s)->flush().ok());
    EXPECT_TRUE((*s)->stats().frame_budget_reached);
    EXPECT_TRUE((*s)->stats().writing_ok);
  }
  {
    // A later run counts the frames already in the file against the budget.
    auto s = store::Store::open(path, options);
    ASSERT_TRUE(s.ok()) << s.error().message;
    EXPECT_EQ((*s)->stats().frame_bytes, 3000u);
    ASSERT_TRUE((*s)->start_session({}).ok());
    EXPECT_EQ((*s)->offer_frame(make_frame(0, 400)), store::FrameOffer::queued);
    EXPECT_EQ((*s)->offer_frame(make_frame(1, 400)), store::FrameOffer::budget);
  }
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  auto info = r->session(1);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->sample_count, 6u);  // nothing else lost
  auto frames = r->frames(1);
  ASSERT_TRUE(frames.ok());
  EXPECT_EQ(frames->size(), 3u);
  auto events = r->events(1);
  ASSERT_TRUE(events.ok());
  EXPECT_TRUE(std::any_of(events->begin(), events->end(), [](const store::EventRow& e) { return e.kind == "note"; }));
}

}  // namespace
