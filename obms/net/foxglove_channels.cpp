// GCC 12 reports a false -Wnull-dereference inside nlohmann::json's array
// construction (detail/conversions/to_json.hpp) once inlined here.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include "obms/net/foxglove_channels.hpp"

#include <openssl/evp.h>

#include <cmath>
#include <numbers>

#include "obms/control/safety_state.hpp"

namespace obms::foxglove {

using proto::Json;

namespace {

// ---- JSON Schema helpers: the well-known Foxglove types are built from the
// same few pieces, so they are composed here rather than written out.
Json number() { return Json{{"type", "number"}}; }
Json integer() { return Json{{"type", "integer"}}; }
Json string() { return Json{{"type", "string"}}; }
Json boolean() { return Json{{"type", "boolean"}}; }
Json array_of(Json items) { return Json{{"type", "array"}, {"items", std::move(items)}}; }
Json object(Json properties, std::string title = {}) {
  Json required = Json::array();
  for (const auto& [k, v] : properties.items()) required.push_back(k);
  Json o{{"type", "object"}, {"properties", std::move(properties)}, {"required", std::move(required)}};
  if (!title.empty()) o["title"] = std::move(title);
  return o;
}
Json time_schema() { return object({{"sec", integer()}, {"nsec", integer()}}, "time"); }
Json vector3() { return object({{"x", number()}, {"y", number()}, {"z", number()}}); }
Json quaternion() { return object({{"x", number()}, {"y", number()}, {"z", number()}, {"w", number()}}); }
Json pose_schema() { return object({{"position", vector3()}, {"orientation", quaternion()}}); }
Json color() { return object({{"r", number()}, {"g", number()}, {"b", number()}, {"a", number()}}); }

Json pose_in_frame_schema() {
  return object({{"timestamp", time_schema()}, {"frame_id", string()}, {"pose", pose_schema()}}, "foxglove.PoseInFrame");
}
Json frame_transform_schema() {
  return object({{"timestamp", time_schema()},
                 {"parent_frame_id", string()},
                 {"child_frame_id", string()},
                 {"translation", vector3()},
                 {"rotation", quaternion()}},
                "foxglove.FrameTransform");
}
Json frame_transforms_schema() {
  Json s = object({{"transforms", array_of(frame_transform_schema())}}, "foxglove.FrameTransforms");
  return s;
}
Json laser_scan_schema() {
  return object({{"timestamp", time_schema()},
                 {"frame_id", string()},
                 {"pose", pose_schema()},
                 {"start_angle", number()},
                 {"end_angle", number()},
                 {"ranges", array_of(number())},
                 {"intensities", array_of(number())}},
                "foxglove.LaserScan");
}
Json log_schema() {
  Json level = integer();
  level["description"] = "0 unknown, 1 debug, 2 info, 3 warning, 4 error, 5 fatal";
  return object({{"timestamp", time_schema()},
                 {"level", level},
                 {"message", string()},
                 {"name", string()},
                 {"file", string()},
                 {"line", integer()}},
                "foxglove.Log");
}
Json scene_update_schema() {
  const Json cylinder = object(
      {{"pose", pose_schema()}, {"size", vector3()}, {"bottom_scale", number()}, {"top_scale", number()}, {"color", color()}});
  const Json line = object({{"type", integer()},
                            {"pose", pose_schema()},
                            {"thickness", number()},
                            {"scale_invariant", boolean()},
                            {"points", array_of(vector3())},
                            {"color", color()},
                            {"colors", array_of(color())},
                            {"indices", array_of(integer())}});
  const Json triangles = object({{"pose", pose_schema()},
                                 {"points", array_of(vector3())},
                                 {"color", color()},
                                 {"colors", array_of(color())},
                                 {"indices", array_of(integer())}});
  const Json any = Json{{"type", "array"}};
  const Json entity = object({{"timestamp", time_schema()},
                              {"frame_id", string()},
                              {"id", string()},
                              {"lifetime", time_schema()},
                              {"frame_locked", boolean()},
                              {"metadata", array_of(object({{"key", string()}, {"value", string()}}))},
                              {"arrows", any},
                              {"cubes", any},
                              {"spheres", any},
                              {"cylinders", array_of(cylinder)},
                              {"lines", array_of(line)},
                              {"triangles", array_of(triangles)},
                              {"texts", any},
                              {"models", any}});
  const Json deletion = object({{"timestamp", time_schema()}, {"type", integer()}, {"id", string()}});
  return object({{"deletions", array_of(deletion)}, {"entities", array_of(entity)}}, "foxglove.SceneUpdate");
}
Json sonar_schema() {
  return object({{"timestamp", time_schema()},
                 {"ranges_m", array_of(number())},
                 {"angles_deg", array_of(number())},
                 {"min_range_m", array_of(number())},
                 {"max_range_m", array_of(number())}},
                "obms.SonarRanges");
}
Json learner_schema() {
  Json out = array_of(number());
  Json nullable_out{{"type", Json::array({"array", "null"})}, {"items", number()}};
  return object({{"timestamp", time_schema()},
                 {"units", integer()},
                 {"learning", boolean()},
                 {"mode", string()},
                 {"learner_out_rad_s", nullable_out},
                 {"wheel_cmd_rad_s", out},
                 {"wheel_meas_rad_s", out}},
                "obms.Learner");
}
Json compressed_image_schema() {
  Json data = string();
  data["contentEncoding"] = "base64";
  Json format = string();
  format["description"] = "jpeg";
  return object({{"timestamp", time_schema()}, {"frame_id", string()}, {"data", data}, {"format", format}},
                "foxglove.CompressedImage");
}
Json camera_calibration_schema() {
  const auto fixed = [](std::size_t n) {
    Json a = array_of(number());
    a["minItems"] = n;
    a["maxItems"] = n;
    return a;
  };
  return object({{"timestamp", time_schema()},
                 {"frame_id", string()},
                 {"width", integer()},
                 {"height", integer()},
                 {"distortion_model", string()},
                 {"D", array_of(number())},
                 {"K", fixed(9)},
                 {"R", fixed(9)},
                 {"P", fixed(12)}},
                "foxglove.CameraCalibration");
}
Json battery_schema() {
  // sensor_msgs/BatteryState's names where they fit (voltage, current,
  // percentage 0..1, temperature), plus the [power] level and the estimate.
  const Json nullable{{"type", Json::array({"number", "null"})}};
  Json s = object({{"timestamp", time_schema()},
                   {"present", boolean()},
                   {"level", string()},
                   {"voltage", nullable},
                   {"current", nullable},
                   {"percentage", nullable},
                   {"temperature", nullable},
                   {"average_current", nullable},
                   {"remaining_s", nullable},
                   {"reason", Json{{"type", Json::array({"string", "null"})}}}},
                  "obms.BatteryState");
  s["properties"]["level"]["enum"] = Json::array({"ok", "warning", "critical", "fault"});
  return s;
}
Json telemetry_schema() {
  // The TCP telemetry object; PROTOCOL.md section 8 is the full reference.
  // Optional members (operator_cmd_rad_s, pose, truth, session, replay...)
  // are described but not required.
  Json s = object({{"type", string()},
                   {"t", number()},
                   {"tick", integer()},
                   {"mode", string()},
                   {"learning", boolean()},
                   {"sonar_m", array_of(number())},
                   {"heading_deg", number()},
                   {"wheel_cmd_rad_s", array_of(number())},
                   {"wheel_meas_rad_s", array_of(number())},
                   {"units", integer()}},
                  "obms.Telemetry");
  s["properties"]["pose"] = Json{{"type", Json::array({"object", "null"})}};
  s["properties"]["truth"] = Json{{"type", Json::array({"object", "null"})}};
  return s;
}

Json vec3(double x, double y, double z = 0.0) { return Json{{"x", x}, {"y", y}, {"z", z}}; }
Json yaw_quaternion(double yaw_rad) {
  return Json{{"x", 0.0}, {"y", 0.0}, {"z", std::sin(yaw_rad / 2.0)}, {"w", std::cos(yaw_rad / 2.0)}};
}
Json identity_pose() { return Json{{"position", vec3(0, 0)}, {"orientation", yaw_quaternion(0.0)}}; }
Json rgba(double r, double g, double b, double a) { return Json{{"r", r}, {"g", g}, {"b", b}, {"a", a}}; }
constexpr double kDegToRad = std::numbers::pi / 180.0;

Json planar_pose(const proto::PlanarPose& p) {
  return Json{{"position", vec3(p.x_m, p.y_m)}, {"orientation", yaw_quaternion(p.heading_deg * kDegToRad)}};
}

// [ns] Unix time of control-clock time t_s (0 before the epoch).
std::uint64_t unix_time_ns(double t_s, std::int64_t unix_ns_at_zero) noexcept {
  const std::int64_t ns = static_cast<std::int64_t>(to_ns(t_s)) + unix_ns_at_zero;
  return ns > 0 ? static_cast<std::uint64_t>(ns) : 0;
}

Json stamp(double t_s, std::int64_t unix_ns_at_zero) {
  const std::uint64_t ns = unix_time_ns(t_s, unix_ns_at_zero);
  return Json{{"sec", ns / 1000000000u}, {"nsec", ns % 1000000000u}};
}

Json stamp(double t_s, const BridgeFacts& f) { return stamp(t_s, f.unix_ns_at_zero); }

Json entity(const Json& timestamp, std::string frame, std::string id, bool frame_locked) {
  return Json{{"timestamp", timestamp},
              {"frame_id", std::move(frame)},
              {"id", std::move(id)},
              {"lifetime", Json{{"sec", 0}, {"nsec", 0}}},  // until replaced
              {"frame_locked", frame_locked},
              {"metadata", Json::array()},
              {"arrows", Json::array()},
              {"cubes", Json::array()},
              {"spheres", Json::array()},
              {"cylinders", Json::array()},
              {"lines", Json::array()},
              {"triangles", Json::array()},
              {"texts", Json::array()},
              {"models", Json::array()}};
}

// The robot in its own frame: the body as a flat cylinder, each sonar beam
// as a fan of triangles out to its current reading.
Json robot_entity(const proto::Telemetry& t, const BridgeFacts& f) {
  Json e = entity(stamp(t.t_s, f), "base_link", "robot", true);
  const double d = 2.0 * f.robot.body_radius_m;
  e["cylinders"].push_back(Json{{"pose", identity_pose()},
                                {"size", vec3(d, d, 0.2)},
                                {"bottom_scale", 1.0},
                                {"top_scale", 1.0},
                                {"color", rgba(0.2, 0.45, 0.9, 0.9)}});
  Json points = Json::array();
  for (std::size_t i = 0; i < f.robot.sonars.size() && i < t.sonar_m.size(); ++i) {
    const auto& s = f.robot.sonars[i];
    const double r = t.sonar_m[i];
    const double a = s.angle_deg * kDegToRad;
    const double h = s.half_angle_deg * kDegToRad;
    const double ox = f.robot.body_radius_m * std::cos(a);
    const double oy = f.robot.body_radius_m * std::sin(a);
    points.push_back(vec3(ox, oy, 0.1));
    points.push_back(vec3(ox + r * std::cos(a - h), oy + r * std::sin(a - h), 0.1));
    points.push_back(vec3(ox + r * std::cos(a + h), oy + r * std::sin(a + h), 0.1));
  }
  e["triangles"].push_back(Json{{"pose", identity_pose()},
                                {"points", std::move(points)},
                                {"color", rgba(1.0, 0.75, 0.1, 0.25)},
                                {"colors", Json::array()},
                                {"indices", Json::array()}});
  return e;
}

Json world_entity(const Json& timestamp, const sim::World& w) {
  Json e = entity(timestamp, "world", "world", false);
  Json points = Json::array();
  for (const auto& s : w.walls) {
    points.push_back(vec3(s.a.x, s.a.y));
    points.push_back(vec3(s.b.x, s.b.y));
  }
  e["lines"].push_back(Json{{"type", 2},  // LINE_LIST: one segment per pair of points
                            {"pose", identity_pose()},
                            {"thickness", 0.05},
                            {"scale_invariant", false},
                            {"points", std::move(points)},
                            {"color", rgba(0.85, 0.85, 0.85, 1.0)},
                            {"colors", Json::array()},
                            {"indices", Json::array()}});
  for (const auto& c : w.circles) {
    const double d = 2.0 * c.radius_m;
    e["cylinders"].push_back(Json{{"pose", Json{{"position", vec3(c.centre.x, c.centre.y, 0.15)}, {"orientation", yaw_quaternion(0)}}},
                                  {"size", vec3(d, d, 0.3)},
                                  {"bottom_scale", 1.0},
                                  {"top_scale", 1.0},
                                  {"color", rgba(0.8, 0.3, 0.3, 1.0)}});
  }
  return e;
}

}  // namespace

std::uint64_t to_ns(double t_s) noexcept {
  if (!(t_s > 0.0)) return 0;
  return static_cast<std::uint64_t>(std::llround(t_s * 1e9));
}

std::uint64_t log_time_ns(double t_s, const BridgeFacts& facts) noexcept {
  return unix_time_ns(t_s, facts.unix_ns_at_zero);
}

namespace {
// Sonars at one spacing, the first at the lowest angle: what a LaserScan
// can say. Returns the spacing [rad], or nothing.
std::optional<double> even_sonar_spacing(const hal::RobotDescription& robot) {
  const auto& s = robot.sonars;
  if (s.size() < 2) return std::nullopt;
  const double step = s[1].angle_deg - s[0].angle_deg;
  if (!(step > 0.0)) return std::nullopt;
  for (std::size_t i = 1; i < s.size(); ++i) {
    if (std::abs(s[i].angle_deg - s[i - 1].angle_deg - step) > 1e-9) return std::nullopt;
  }
  return step * kDegToRad;
}
}  // namespace

Json time_json(double t_s) {
  const std::uint64_t ns = to_ns(t_s);
  return Json{{"sec", ns / 1000000000u}, {"nsec", ns % 1000000000u}};
}

std::vector<ChannelSpec> channels(const BridgeFacts& facts) {
  std::vector<ChannelSpec> out;
  out.push_back({Channel::telemetry, "/obms/telemetry", "obms.Telemetry", telemetry_schema().dump()});
  out.push_back({Channel::sonar, "/obms/sonar", "obms.SonarRanges", sonar_schema().dump()});
  out.push_back({Channel::pose, "/obms/pose", "foxglove.PoseInFrame", pose_in_frame_schema().dump()});
  if (facts.world) out.push_back({Channel::truth, "/obms/truth", "foxglove.PoseInFrame", pose_in_frame_schema().dump()});
  out.push_back({Channel::tf, "/tf", "foxglove.FrameTransforms", frame_transforms_schema().dump()});
  out.push_back({Channel::scene, "/obms/scene", "foxglove.SceneUpdate", scene_update_schema().dump()});
  out.push_back({Channel::log, "/obms/log", "foxglove.Log", log_schema().dump()});
  out.push_back({Channel::learner, "/obms/learner", "obms.Learner", learner_schema().dump()});
  out.push_back({Channel::battery, "/obms/battery", "obms.BatteryState", battery_schema().dump()});
  if (even_sonar_spacing(facts.robot)) {
    out.push_back({Channel::sonar_scan, "/obms/sonar_scan", "foxglove.LaserScan", laser_scan_schema().dump()});
  }
  if (facts.camera) {
    out.push_back({Channel::camera, "/obms/camera", "foxglove.CompressedImage", compressed_image_schema().dump()});
    out.push_back({Channel::camera_calibration, "/obms/camera_calibration", "foxglove.CameraCalibration",
                   camera_calibration_schema().dump()});
  }
  return out;
}

Json tick_message(Channel channel, const proto::Telemetry& t, const BridgeFacts& facts, bool with_world) {
  switch (channel) {
    case Channel::telemetry:
      return proto::to_json(t);
    case Channel::sonar: {
      Json angles = Json::array(), lo = Json::array(), hi = Json::array();
      for (const auto& s : facts.robot.sonars) {
        angles.push_back(s.angle_deg);
        lo.push_back(s.min_range_m);
        hi.push_back(s.max_range_m);
      }
      return Json{{"timestamp", stamp(t.t_s, facts)},
                  {"ranges_m", t.sonar_m},
                  {"angles_deg", std::move(angles)},
                  {"min_range_m", std::move(lo)},
                  {"max_range_m", std::move(hi)}};
    }
    case Channel::pose:
      if (!t.pose) return Json();
      return Json{{"timestamp", stamp(t.t_s, facts)}, {"frame_id", "odom"}, {"pose", planar_pose(*t.pose)}};
    case Channel::truth:
      if (!t.truth) return Json();
      return Json{{"timestamp", stamp(t.t_s, facts)}, {"frame_id", "world"}, {"pose", planar_pose(*t.truth)}};
    case Channel::tf: {
      // One tree: world -> odom (what puts base_link on the true pose, when
      // a world and its truth are known), odom -> base_link, base_link ->
      // each sonar's frame (its beam along x).
      if (!t.pose) return Json();
      const Json ts = stamp(t.t_s, facts);
      auto transform = [&ts](const char* parent, std::string child, double x, double y, double yaw, double z = 0.0) {
        return Json{{"timestamp", ts},
                    {"parent_frame_id", parent},
                    {"child_frame_id", std::move(child)},
                    {"translation", vec3(x, y, z)},
                    {"rotation", yaw_quaternion(yaw)}};
      };
      Json list = Json::array();
      const double yaw = t.pose->heading_deg * kDegToRad;
      if (facts.world && t.truth) {
        // world_odom = truth * odom_base^-1 (planar poses)
        const double c = std::cos(yaw), s = std::sin(yaw);
        const double ix = -(c * t.pose->x_m + s * t.pose->y_m), iy = -(-s * t.pose->x_m + c * t.pose->y_m);
        const double ty = t.truth->heading_deg * kDegToRad;
        const double tc = std::cos(ty), tsn = std::sin(ty);
        list.push_back(transform("world", "odom", t.truth->x_m + tc * ix - tsn * iy, t.truth->y_m + tsn * ix + tc * iy,
                                 ty - yaw));
      }
      list.push_back(transform("odom", "base_link", t.pose->x_m, t.pose->y_m, yaw));
      for (std::size_t i = 0; i < facts.robot.sonars.size(); ++i) {
        const double a = facts.robot.sonars[i].angle_deg * kDegToRad;
        const double r = facts.robot.body_radius_m;
        list.push_back(transform("base_link", "sonar_" + std::to_string(i), r * std::cos(a), r * std::sin(a), a, 0.1));
      }
      if (facts.camera && facts.camera->mount) {
        // base_link -> camera: where the images' optical frame sits, so the
        // 3D panel draws the camera and its calibration's frustum on the robot.
        const CameraMount& m = *facts.camera->mount;
        const auto q = camera_rotation(m);
        list.push_back(Json{{"timestamp", ts},
                            {"parent_frame_id", "base_link"},
                            {"child_frame_id", kCameraFrameId},
                            {"translation", vec3(m.x_m, m.y_m, m.z_m)},
                            {"rotation", Json{{"x", q[0]}, {"y", q[1]}, {"z", q[2]}, {"w", q[3]}}}});
      }
      return Json{{"transforms", std::move(list)}};
    }
    case Channel::sonar_scan: {
      // From the body's centre: each range plus the body radius, so the
      // points land where the echoes are.
      const auto step = even_sonar_spacing(facts.robot);
      if (!step) return Json();
      Json ranges = Json::array();
      for (std::size_t i = 0; i < facts.robot.sonars.size() && i < t.sonar_m.size(); ++i) {
        ranges.push_back(t.sonar_m[i] + facts.robot.body_radius_m);
      }
      return Json{{"timestamp", stamp(t.t_s, facts)},
                  {"frame_id", "base_link"},
                  {"pose", identity_pose()},
                  {"start_angle", facts.robot.sonars.front().angle_deg * kDegToRad},
                  {"end_angle", facts.robot.sonars.back().angle_deg * kDegToRad},
                  {"ranges", std::move(ranges)},
                  {"intensities", Json::array()}};
    }
    case Channel::scene: {
      Json entities = Json::array({robot_entity(t, facts)});
      if (with_world && facts.world) entities.push_back(world_entity(stamp(t.t_s, facts), *facts.world));
      return Json{{"deletions", Json::array()}, {"entities", std::move(entities)}};
    }
    case Channel::learner:
      return Json{{"timestamp", stamp(t.t_s, facts)},
                  {"units", t.units},
                  {"learning", t.learning},
                  {"mode", t.mode},
                  {"learner_out_rad_s", t.learner_out_rad_s ? Json(*t.learner_out_rad_s) : Json()},
                  {"wheel_cmd_rad_s", t.wheel_cmd_rad_s},
                  {"wheel_meas_rad_s", t.wheel_meas_rad_s}};
    case Channel::battery: {
      if (!t.battery) return Json();  // no battery sensor: nothing to show
      const proto::BatteryInfo& b = *t.battery;
      const auto opt = [](const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); };
      return Json{{"timestamp", stamp(t.t_s, facts)},
                  {"present", true},
                  {"level", b.level},
                  {"voltage", opt(b.voltage_v)},
                  {"current", opt(b.current_a)},
                  {"percentage", opt(b.charge)},
                  {"temperature", opt(b.temperature_c)},
                  {"average_current", opt(b.average_current_a)},
                  {"remaining_s", opt(b.remaining_s)},
                  {"reason", b.reason ? Json(*b.reason) : Json(nullptr)}};
    }
    case Channel::log:
    case Channel::camera:
    case Channel::camera_calibration:
      return Json();  // not per tick: per event, per camera frame
  }
  return Json();
}

std::array<double, 4> camera_rotation(const CameraMount& m) noexcept {
  // q = yaw about z, then pitch about the turned y (positive: the view tips
  // down), then the fixed turn of an optical frame (z forward, x right, y
  // down), {-1/2, 1/2, -1/2, 1/2}.
  auto mul = [](const std::array<double, 4>& a, const std::array<double, 4>& b) {
    return std::array<double, 4>{a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1],
                                 a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
                                 a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3],
                                 a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2]};
  };
  const double hy = 0.5 * m.yaw_deg * kDegToRad, hp = 0.5 * m.pitch_deg * kDegToRad;
  const std::array<double, 4> yaw{0.0, 0.0, std::sin(hy), std::cos(hy)};
  const std::array<double, 4> pitch{0.0, std::sin(hp), 0.0, std::cos(hp)};
  const std::array<double, 4> optical{-0.5, 0.5, -0.5, 0.5};
  return mul(mul(yaw, pitch), optical);
}

std::string base64(const std::string& bytes) {
  // OpenSSL's encoder (already a dependency, for HMAC): standard alphabet,
  // '=' padding, no line breaks; it writes 4 characters per 3 bytes and a NUL.
  std::string out(4 * ((bytes.size() + 2) / 3) + 1, '\0');
  const int n = ::EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()),
                                  reinterpret_cast<const unsigned char*>(bytes.data()), static_cast<int>(bytes.size()));
  out.resize(static_cast<std::size_t>(n));
  return out;
}

Json camera_message(double t_s, const std::string& jpeg, std::int64_t unix_ns_at_zero) {
  return Json{{"timestamp", stamp(t_s, unix_ns_at_zero)}, {"frame_id", kCameraFrameId}, {"data", base64(jpeg)}, {"format", "jpeg"}};
}

Json calibration_message(double t_s, const CameraFacts& c, std::int64_t unix_ns_at_zero) {
  return Json{{"timestamp", stamp(t_s, unix_ns_at_zero)},
              {"frame_id", kCameraFrameId},
              {"width", c.width},
              {"height", c.height},
              {"distortion_model", "plumb_bob"},
              {"D", Json::array({0.0, 0.0, 0.0, 0.0, 0.0})},
              {"K", Json::array({c.fx_px, 0.0, c.cx_px, 0.0, c.fy_px, c.cy_px, 0.0, 0.0, 1.0})},
              {"R", Json::array({1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0})},
              {"P", Json::array({c.fx_px, 0.0, c.cx_px, 0.0, 0.0, c.fy_px, c.cy_px, 0.0, 0.0, 0.0, 1.0, 0.0})}};
}

Json log_message(const Json& event, double t_s, std::int64_t unix_ns_at_zero) {
  const std::string kind = event.value("event", event.value("type", std::string("event")));
  // Faults and emergency stops are what a watcher must not miss.
  int level = 2;
  if (kind == "fault" || kind == "store_fault") level = 4;
  if (kind == "battery") {
    const std::string l = event.value("level", std::string());
    level = l == "warning" ? 3 : (l == "critical" || l == "fault") ? 4 : 2;
  }
  if (kind == "estop" || kind == "deadman" || kind == "shutdown") level = 3;
  if (kind == "mode" && safety_of_state_name(event.value("mode", std::string())) == SafetyState::estop) level = 3;
  return Json{{"timestamp", stamp(t_s, unix_ns_at_zero)},
              {"level", level},
              {"message", event.dump()},
              {"name", "obms." + kind},
              {"file", ""},
              {"line", 0}};
}

}  // namespace obms::foxglove
