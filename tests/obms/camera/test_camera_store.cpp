// The camera and the store (issue 30): the pipeline captures for the
// recording only while the recording wants frames (a session open, the
// budget not reached), even with nobody watching; a replay's frames come
// from a real database file paced by the replayed sample's recorded time;
// base_link -> camera in /tf from [camera] mount_*; and the new keys.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>

#include "hal/camera/sim_camera.hpp"
#include "obms/camera/camera_pipeline.hpp"
#include "obms/camera/replay_frames.hpp"
#include "obms/config.hpp"
#include "obms/net/foxglove_channels.hpp"
#include "store/store.hpp"
#include "tests/support/temp_dir.hpp"
#include "tests/obms/camera/camera_test_world.hpp"

namespace {

using camera_test::one_wall;

TEST(CameraRecording, CapturesWithoutAViewerOnlyWhileTheRecordingWantsFrames) {
  std::mutex m;
  std::condition_variable cv;
  std::size_t got = 0;
  std::atomic<std::size_t> poses_asked{0};
  std::atomic<bool> wanted{false};
  auto camera = std::make_unique<hal::SimCamera>(one_wall(), sim::CameraOptions{}, [&] {
    ++poses_asked;
    return std::optional{std::pair{common::from_seconds(1.0), hal::Pose2D{0.0, 0.0, 0.0}}};
  });
  obms::CameraPipeline pipe(std::move(camera), 50.0, 80, [&](std::shared_ptr<const obms::JpegFrame>) {
    std::lock_guard lock(m);
    ++got;
    cv.notify_all();
  });
  pipe.set_recording(40.0, [&] { return wanted.load(); });
  ASSERT_TRUE(pipe.start());
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // more than two of its 0.25 s polls
  EXPECT_EQ(poses_asked.load(), 0u) << "no session open: nothing is captured";
  wanted = true;
  {
    std::unique_lock lock(m);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(10), [&] { return got >= 3; }));
  }
  wanted = false;
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // one frame may be under way
  const std::size_t after_stop = poses_asked.load();
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_EQ(poses_asked.load(), after_stop) << "the session closed: capture stops";
  pipe.stop();
}

proto::Telemetry replay_tick(std::uint64_t session, double recorded_t_s) {
  proto::Telemetry t;
  t.t_s = 100.0 + recorded_t_s;
  t.replay = proto::ReplayInfo{session, 0, recorded_t_s, "teleop", 1.0, 0, 10};
  return t;
}

TEST(ReplayFrames, ServesTheRecordedFramesAsTheReplayReachesThem) {
  obms_test::TempDir dir;
  const std::string path = dir.file("replay.db");
  auto st = store::Store::open(path);
  ASSERT_TRUE(st.ok()) << st.error().message;
  ASSERT_TRUE((*st)->start_session({}).ok());
  for (int i = 0; i < 4; ++i) {  // frames at 0.5, 1.0, 1.5, 2.0 s
    auto f = std::make_shared<store::FrameRecord>();
    f->capture_t = common::from_seconds(0.5 * (i + 1));
    f->width = 320;
    f->height = 240;
    f->data = std::string("\xff\xd8 frame ") + std::to_string(i);
    ASSERT_EQ((*st)->offer_frame(f), store::FrameOffer::queued);
  }
  ASSERT_TRUE((*st)->flush().ok());

  obms::ReplayFrames frames(path);
  EXPECT_FALSE(frames.on_tick(proto::Telemetry{}).has_value()) << "no replay, no frame";
  EXPECT_FALSE(frames.active());
  EXPECT_FALSE(frames.on_tick(replay_tick(1, 0.4)).has_value()) << "before the first frame";
  EXPECT_TRUE(frames.active());
  auto a = frames.on_tick(replay_tick(1, 0.55));
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->data, std::string("\xff\xd8 frame 0"));
  EXPECT_FALSE(frames.on_tick(replay_tick(1, 0.6)).has_value()) << "a frame is shown once";
  // A jump (a fast replay, ticks coalesced): the newest frame due, not a backlog.
  auto b = frames.on_tick(replay_tick(1, 1.7));
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->data, std::string("\xff\xd8 frame 2"));
  EXPECT_FALSE(frames.on_tick(replay_tick(2, 5.0)).has_value()) << "another session has no frames";
  EXPECT_FALSE(frames.on_tick(proto::Telemetry{}).has_value());
  EXPECT_FALSE(frames.active());
  EXPECT_EQ(frames.served(), 2u);
}

// Rotates v by the quaternion q = {x, y, z, w}.
std::array<double, 3> rotate(const std::array<double, 4>& q, const std::array<double, 3>& v) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const std::array<double, 3> u{x, y, z};
  auto cross = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return std::array<double, 3>{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  };
  const auto t = cross(u, v);
  const std::array<double, 3> t2{2 * t[0], 2 * t[1], 2 * t[2]};
  const auto c = cross(u, t2);
  return {v[0] + w * t2[0] + c[0], v[1] + w * t2[1] + c[1], v[2] + w * t2[2] + c[2]};
}

void expect_near3(const std::array<double, 3>& a, const std::array<double, 3>& b, const char* what) {
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a[static_cast<std::size_t>(i)], b[static_cast<std::size_t>(i)], 1e-12) << what;
}

TEST(CameraTransform, TheOpticalFrameLooksAlongTheMount) {
  // Level and straight ahead: the view (optical z) is base_link's x, the
  // image's right (optical x) is -y, its down (optical y) is -z.
  const auto q0 = obms::foxglove::camera_rotation({});
  expect_near3(rotate(q0, {0, 0, 1}), {1, 0, 0}, "view forward");
  expect_near3(rotate(q0, {1, 0, 0}), {0, -1, 0}, "right is -y");
  expect_near3(rotate(q0, {0, 1, 0}), {0, 0, -1}, "down is -z");
  // Turned 90 degrees left and tipped 30 degrees down.
  const auto q = obms::foxglove::camera_rotation({0.2, 0.0, 0.5, 90.0, 30.0});
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  expect_near3(rotate(q, {0, 0, 1}), {0, c, -s}, "view left and down");

  obms::foxglove::BridgeFacts facts;
  facts.camera = obms::foxglove::CameraFacts{320, 240, 277.0, 277.0, 160.0, 120.0,
                                             obms::foxglove::CameraMount{0.15, -0.05, 0.42, 0.0, 10.0}};
  proto::Telemetry t;
  t.t_s = 2.0;
  t.pose = proto::PlanarPose{1.0, 2.0, 0.0};
  const auto tf = obms::foxglove::tick_message(obms::foxglove::Channel::tf, t, facts, false);
  const proto::Json* cam = nullptr;
  for (const auto& x : tf["transforms"]) {
    if (x["child_frame_id"] == "camera") cam = &x;
  }
  ASSERT_NE(cam, nullptr) << tf.dump();
  EXPECT_EQ((*cam)["parent_frame_id"], "base_link");
  EXPECT_DOUBLE_EQ((*cam)["translation"]["x"].get<double>(), 0.15);
  EXPECT_DOUBLE_EQ((*cam)["translation"]["y"].get<double>(), -0.05);
  EXPECT_DOUBLE_EQ((*cam)["translation"]["z"].get<double>(), 0.42);
  facts.camera->mount.reset();  // an export: the mount is not recorded
  const auto none = obms::foxglove::tick_message(obms::foxglove::Channel::tf, t, facts, false);
  for (const auto& x : none["transforms"]) EXPECT_NE(x["child_frame_id"], "camera");
}

TEST(CameraConfig, RecordingAndMountKeys) {
  auto c = obms::parse_config("[camera]\nrecord_rate_hz = 4\nrecord_budget_mb = 64\nmount_x_m = 0.1\n"
                              "mount_z_m = 0.3\nmount_pitch_deg = 15\n",
                              "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->camera.record_rate_hz, 4.0);
  EXPECT_EQ(c->camera.record_budget_mb, 64.0);
  EXPECT_EQ(c->camera.mount_pitch_deg, 15.0);
  EXPECT_TRUE(obms::validate(*c));
  obms::Config d;
  EXPECT_EQ(d.camera.record_rate_hz, 2.0);
  EXPECT_EQ(d.camera.mount_z_m, 0.5);  // the sim camera's height
  auto fast = obms::parse_config("[camera]\nrate_hz = 5\nrecord_rate_hz = 8\n", "obms.toml");
  ASSERT_TRUE(fast);
  auto v = obms::validate(*fast);
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("camera.record_rate_hz"), std::string::npos) << v.error().message;
  auto pitch = obms::parse_config("[camera]\nmount_pitch_deg = 120\n", "obms.toml");
  ASSERT_TRUE(pitch);
  auto p = obms::validate(*pitch);
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("camera.mount_pitch_deg"), std::string::npos) << p.error().message;
}

}  // namespace
