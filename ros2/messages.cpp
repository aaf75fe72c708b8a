#include "ros2/messages.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <numbers>
#include <set>

namespace ros2 {

namespace {

static_assert(std::endian::native == std::endian::little, "the CDR writer below writes host order as little-endian");

constexpr double kDegToRad = std::numbers::pi / 180.0;

// XCDR1 (classic CDR), little-endian: each primitive aligned to its size
// counted from the end of the 4-byte encapsulation header; strings as a
// uint32 length counting the NUL, the bytes, the NUL; sequences as a uint32
// count and the elements; fixed arrays as the elements alone.
class CdrWriter {
 public:
  CdrWriter() : out_{'\x00', '\x01', '\x00', '\x00'} {}  // CDR_LE, no options
  template <class T>
  void put(T v) {
    align(sizeof(T));
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out_.append(b, sizeof(T));
  }
  void f64(double v) { put(v); }
  void f32(float v) { put(v); }
  void u32(std::uint32_t v) { put(v); }
  void i32(std::int32_t v) { put(v); }
  void u8(std::uint8_t v) { put(v); }
  void str(std::string_view s) {
    u32(static_cast<std::uint32_t>(s.size() + 1));
    out_.append(s);
    out_.push_back('\0');
  }
  void count(std::size_t n) { u32(static_cast<std::uint32_t>(n)); }
  /// Bytes with no alignment (uint8[] / char[N] bodies).
  void bytes(const void* p, std::size_t n) { out_.append(static_cast<const char*>(p), n); }
  std::string take() { return std::move(out_); }

 private:
  void align(std::size_t n) {
    while ((out_.size() - 4) % n != 0) out_.push_back('\0');
  }
  std::string out_;
};

class CdrReader {
 public:
  explicit CdrReader(std::string_view in) : in_(in) {}
  bool header(std::string& error) {
    if (in_.size() < 4) return fail(error, "shorter than the 4-byte encapsulation header");
    if (in_[0] != '\0' || (in_[1] != '\x01' && in_[1] != '\x00')) {
      return fail(error, "encapsulation is not CDR (XCDR1)");
    }
    little_ = in_[1] == '\x01';
    pos_ = 4;
    return true;
  }
  bool f64(double& v, std::string& error) {
    while ((pos_ - 4) % 8 != 0) ++pos_;
    if (pos_ + 8 > in_.size()) return fail(error, "ends inside a float64 at byte " + std::to_string(pos_));
    unsigned char b[8];
    std::memcpy(b, in_.data() + pos_, 8);
    if (!little_) std::reverse(b, b + 8);
    std::memcpy(&v, b, 8);
    pos_ += 8;
    return true;
  }

 private:
  static bool fail(std::string& error, std::string what) {
    error = std::move(what);
    return false;
  }
  std::string_view in_;
  std::size_t pos_ = 0;
  bool little_ = true;
};

void time(CdrWriter& w, std::int64_t unix_ns) {
  // builtin_interfaces/Time: sec may be negative, nanosec in [0, 1e9).
  std::int64_t sec = unix_ns / 1000000000;
  std::int64_t nsec = unix_ns % 1000000000;
  if (nsec < 0) {
    nsec += 1000000000;
    --sec;
  }
  w.i32(static_cast<std::int32_t>(sec));
  w.u32(static_cast<std::uint32_t>(nsec));
}
void header(CdrWriter& w, std::int64_t unix_ns, std::string_view frame) {
  time(w, unix_ns);
  w.str(frame);
}
void vec3(CdrWriter& w, double x, double y, double z) {
  w.f64(x);
  w.f64(y);
  w.f64(z);
}
void yaw_quaternion(CdrWriter& w, double yaw_rad) {
  w.f64(0.0);
  w.f64(0.0);
  w.f64(std::sin(yaw_rad / 2.0));
  w.f64(std::cos(yaw_rad / 2.0));
}
void zero_covariance(CdrWriter& w) {
  for (int i = 0; i < 36; ++i) w.f64(0.0);
}

struct Planar {
  double x, y, yaw;
};
Planar planar(const proto::PlanarPose& p) { return {p.x_m, p.y_m, p.heading_deg * kDegToRad}; }
Planar inverse(const Planar& p) {
  const double c = std::cos(p.yaw), s = std::sin(p.yaw);
  return {-(c * p.x + s * p.y), -(-s * p.x + c * p.y), -p.yaw};
}
Planar compose(const Planar& a, const Planar& b) {
  const double c = std::cos(a.yaw), s = std::sin(a.yaw);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, a.yaw + b.yaw};
}

void transform_stamped(CdrWriter& w, std::int64_t unix_ns, std::string_view parent, std::string_view child,
                       const Planar& p, double z = 0.0) {
  header(w, unix_ns, parent);
  w.str(child);
  vec3(w, p.x, p.y, z);
  yaw_quaternion(w, p.yaw);
}

// The .msg texts, field lines only (no comments), as ROS 2 Humble defines
// them; a schema is a type's text followed by those of every type it uses.
struct Definition {
  std::string text;
  std::vector<std::string> uses;  ///< full names of the types its fields use
};
const std::map<std::string, Definition, std::less<>>& definitions() {
  static const std::map<std::string, Definition, std::less<>> d = {
      {"builtin_interfaces/msg/Time", {"int32 sec\nuint32 nanosec\n", {}}},
      {"std_msgs/msg/Header", {"builtin_interfaces/Time stamp\nstring frame_id\n", {"builtin_interfaces/msg/Time"}}},
      {"geometry_msgs/msg/Point", {"float64 x\nfloat64 y\nfloat64 z\n", {}}},
      {"geometry_msgs/msg/Vector3", {"float64 x\nfloat64 y\nfloat64 z\n", {}}},
      {"geometry_msgs/msg/Quaternion", {"float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n", {}}},
      {"geometry_msgs/msg/Pose",
       {"geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        {"geometry_msgs/msg/Point", "geometry_msgs/msg/Quaternion"}}},
      {"geometry_msgs/msg/PoseWithCovariance",
       {"geometry_msgs/Pose pose\nfloat64[36] covariance\n", {"geometry_msgs/msg/Pose"}}},
      {"geometry_msgs/msg/Twist",
       {"geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n", {"geometry_msgs/msg/Vector3"}}},
      {"geometry_msgs/msg/TwistWithCovariance",
       {"geometry_msgs/Twist twist\nfloat64[36] covariance\n", {"geometry_msgs/msg/Twist"}}},
      {"geometry_msgs/msg/Transform",
       {"geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
        {"geometry_msgs/msg/Vector3", "geometry_msgs/msg/Quaternion"}}},
      {"geometry_msgs/msg/TransformStamped",
       {"std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
        {"std_msgs/msg/Header", "geometry_msgs/msg/Transform"}}},
      {"nav_msgs/msg/Odometry",
       {"std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
        "geometry_msgs/TwistWithCovariance twist\n",
        {"std_msgs/msg/Header", "geometry_msgs/msg/PoseWithCovariance", "geometry_msgs/msg/TwistWithCovariance"}}},
      {"tf2_msgs/msg/TFMessage",
       {"geometry_msgs/TransformStamped[] transforms\n", {"geometry_msgs/msg/TransformStamped"}}},
      {"sensor_msgs/msg/Range",
       {"uint8 ULTRASOUND=0\nuint8 INFRARED=1\nstd_msgs/Header header\nuint8 radiation_type\nfloat32 field_of_view\n"
        "float32 min_range\nfloat32 max_range\nfloat32 range\n",
        {"std_msgs/msg/Header"}}},
      {"sensor_msgs/msg/JointState",
       {"std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        {"std_msgs/msg/Header"}}},
      {"std_msgs/msg/String", {"string data\n", {}}},
      {"std_msgs/msg/Float64", {"float64 data\n", {}}},
      {"std_msgs/msg/UInt32", {"uint32 data\n", {}}},
      {"std_msgs/msg/MultiArrayDimension", {"string label\nuint32 size\nuint32 stride\n", {}}},
      {"std_msgs/msg/MultiArrayLayout",
       {"std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n", {"std_msgs/msg/MultiArrayDimension"}}},
      {"std_msgs/msg/Float64MultiArray",
       {"std_msgs/MultiArrayLayout layout\nfloat64[] data\n", {"std_msgs/msg/MultiArrayLayout"}}},
      {"sensor_msgs/msg/BatteryState",
       {"uint8 POWER_SUPPLY_STATUS_UNKNOWN=0\nuint8 POWER_SUPPLY_STATUS_CHARGING=1\n"
        "uint8 POWER_SUPPLY_STATUS_DISCHARGING=2\nuint8 POWER_SUPPLY_STATUS_NOT_CHARGING=3\n"
        "uint8 POWER_SUPPLY_STATUS_FULL=4\nuint8 POWER_SUPPLY_HEALTH_UNKNOWN=0\nuint8 POWER_SUPPLY_HEALTH_GOOD=1\n"
        "uint8 POWER_SUPPLY_HEALTH_OVERHEAT=2\nuint8 POWER_SUPPLY_HEALTH_DEAD=3\n"
        "uint8 POWER_SUPPLY_HEALTH_OVERVOLTAGE=4\nuint8 POWER_SUPPLY_HEALTH_UNSPEC_FAILURE=5\n"
        "uint8 POWER_SUPPLY_HEALTH_COLD=6\nuint8 POWER_SUPPLY_HEALTH_WATCHDOG_TIMER_EXPIRE=7\n"
        "uint8 POWER_SUPPLY_HEALTH_SAFETY_TIMER_EXPIRE=8\nuint8 POWER_SUPPLY_TECHNOLOGY_UNKNOWN=0\n"
        "uint8 POWER_SUPPLY_TECHNOLOGY_NIMH=1\nuint8 POWER_SUPPLY_TECHNOLOGY_LION=2\n"
        "uint8 POWER_SUPPLY_TECHNOLOGY_LIPO=3\nuint8 POWER_SUPPLY_TECHNOLOGY_LIFE=4\n"
        "uint8 POWER_SUPPLY_TECHNOLOGY_NICD=5\nuint8 POWER_SUPPLY_TECHNOLOGY_LIMN=6\n"
        "std_msgs/Header header\nfloat32 voltage\nfloat32 temperature\nfloat32 current\nfloat32 charge\n"
        "float32 capacity\nfloat32 design_capacity\nfloat32 percentage\nuint8 power_supply_status\n"
        "uint8 power_supply_health\nuint8 power_supply_technology\nbool present\nfloat32[] cell_voltage\n"
        "float32[] cell_temperature\nstring location\nstring serial_number\n",
        {"std_msgs/msg/Header"}}},
      {"sensor_msgs/msg/CompressedImage",
       {"std_msgs/Header header\nstring format\nuint8[] data\n", {"std_msgs/msg/Header"}}},
      {"sensor_msgs/msg/RegionOfInterest",
       {"uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n", {}}},
      {"sensor_msgs/msg/CameraInfo",
       {"std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\n"
        "float64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\n"
        "sensor_msgs/RegionOfInterest roi\n",
        {"std_msgs/msg/Header", "sensor_msgs/msg/RegionOfInterest"}}},
      {"rmw_dds_common/msg/Gid", {"char[24] data\n", {}}},
      {"rmw_dds_common/msg/NodeEntitiesInfo",
       {"string<=256 node_namespace\nstring<=256 node_name\nGid[] reader_gid_seq\nGid[] writer_gid_seq\n",
        {"rmw_dds_common/msg/Gid"}}},
      {"rmw_dds_common/msg/ParticipantEntitiesInfo",
       {"Gid gid\nNodeEntitiesInfo[] node_entities_info_seq\n",
        {"rmw_dds_common/msg/Gid", "rmw_dds_common/msg/NodeEntitiesInfo"}}},
  };
  return d;
}

void collect_uses(std::string_view type, std::vector<std::string>& order, std::set<std::string, std::less<>>& seen) {
  const auto it = definitions().find(type);
  if (it == definitions().end()) return;
  for (const std::string& u : it->second.uses) {
    if (seen.insert(u).second) {
      order.push_back(u);
      collect_uses(u, order, seen);
    }
  }
}

}  // namespace

std::string dds_topic(std::string_view ros_topic) { return "rt" + std::string(ros_topic); }

std::string dds_type(std::string_view ros_type) {
  // pkg/msg/Type -> pkg::msg::dds_::Type_
  const auto last = ros_type.rfind('/');
  if (last == std::string_view::npos) return std::string(ros_type);
  std::string ns(ros_type.substr(0, last));
  for (std::size_t p = ns.find('/'); p != std::string::npos; p = ns.find('/', p + 2)) ns.replace(p, 1, "::");
  return ns + "::dds_::" + std::string(ros_type.substr(last + 1)) + "_";
}

std::string sonar_frame(std::size_t i) { return "sonar_" + std::to_string(i); }
std::string sonar_topic(std::size_t i) { return "/sonar/" + sonar_frame(i); }

std::vector<Topic> topics(const Facts& facts) {
  std::vector<Topic> out = {
      {"/odom", "nav_msgs/msg/Odometry", Qos::reliable},
      {"/tf", "tf2_msgs/msg/TFMessage", Qos::tf},
      {"/tf_static", "tf2_msgs/msg/TFMessage", Qos::latched},
      {"/joint_states", "sensor_msgs/msg/JointState", Qos::reliable},
  };
  for (std::size_t i = 0; i < facts.robot.sonars.size(); ++i) {
    out.push_back({sonar_topic(i), "sensor_msgs/msg/Range", Qos::sensor_data});
  }
  out.push_back({"/bumpers", "std_msgs/msg/UInt32", Qos::reliable});
  if (facts.robot.has_compass) out.push_back({"/compass", "std_msgs/msg/Float64", Qos::sensor_data});
  out.push_back({"/obms/mode", "std_msgs/msg/String", Qos::latched});
  out.push_back({"/obms/learner_out", "std_msgs/msg/Float64MultiArray", Qos::reliable});
  // Battery drivers publish BatteryState with the default QoS.
  if (facts.battery) out.push_back({std::string(kBatteryTopic), "sensor_msgs/msg/BatteryState", Qos::reliable});
  if (facts.camera) {
    // Camera drivers' images and their info: the sensor data profile
    // (image_transport subscribers ask for best effort).
    out.push_back({std::string(kImageTopic), "sensor_msgs/msg/CompressedImage", Qos::sensor_data});
    out.push_back({std::string(kCameraInfoTopic), "sensor_msgs/msg/CameraInfo", Qos::sensor_data});
  }
  return out;
}

std::int64_t unix_ns_of(double t_s, std::int64_t unix_ns_at_zero) noexcept {
  return unix_ns_at_zero + static_cast<std::int64_t>(std::llround(t_s * 1e9));
}

std::vector<Message> tick_messages(const proto::Telemetry& t, const Facts& facts, std::int64_t unix_ns) {
  std::vector<Message> out;
  const hal::RobotDescription& robot = facts.robot;
  if (t.pose) {
    const Planar p = planar(*t.pose);
    // Twist in the child frame (base_link), from the measured wheel speeds.
    const double wl = t.wheel_meas_rad_s[0], wr = t.wheel_meas_rad_s[1];
    const double v = robot.wheel_radius_m * (wr + wl) / 2.0;
    const double w_z = robot.wheel_base_m > 0 ? robot.wheel_radius_m * (wr - wl) / robot.wheel_base_m : 0.0;
    CdrWriter odom;
    header(odom, unix_ns, "odom");
    odom.str("base_link");
    vec3(odom, p.x, p.y, 0.0);
    yaw_quaternion(odom, p.yaw);
    zero_covariance(odom);
    vec3(odom, v, 0.0, 0.0);
    vec3(odom, 0.0, 0.0, w_z);
    zero_covariance(odom);
    out.push_back({"/odom", odom.take()});

    CdrWriter tf;
    const bool with_world = facts.world_known && t.truth;
    tf.count(with_world ? 2 : 1);
    if (with_world) {
      // world -> odom is whatever puts base_link at the true pose:
      // truth = world_odom * odom_base, so world_odom = truth * odom_base^-1.
      transform_stamped(tf, unix_ns, "world", "odom", compose(planar(*t.truth), inverse(p)));
    }
    transform_stamped(tf, unix_ns, "odom", "base_link", p);
    out.push_back({"/tf", tf.take()});
  }

  CdrWriter joints;
  header(joints, unix_ns, "base_link");
  joints.count(2);
  joints.str("left_wheel_joint");
  joints.str("right_wheel_joint");
  joints.count(0);  // position: telemetry carries no wheel angle
  joints.count(2);
  joints.f64(t.wheel_meas_rad_s[0]);
  joints.f64(t.wheel_meas_rad_s[1]);
  joints.count(0);
  out.push_back({"/joint_states", joints.take()});

  for (std::size_t i = 0; i < robot.sonars.size() && i < t.sonar_m.size(); ++i) {
    const hal::SonarSpec& s = robot.sonars[i];
    CdrWriter r;
    header(r, unix_ns, sonar_frame(i));
    r.u8(0);  // ULTRASOUND
    r.f32(static_cast<float>(2.0 * s.half_angle_deg * kDegToRad));
    r.f32(static_cast<float>(s.min_range_m));
    r.f32(static_cast<float>(s.max_range_m));
    r.f32(static_cast<float>(t.sonar_m[i]));
    out.push_back({sonar_topic(i), r.take()});
  }

  CdrWriter bumpers;
  bumpers.u32(t.bumpers);
  out.push_back({"/bumpers", bumpers.take()});

  if (robot.has_compass) {
    CdrWriter compass;
    compass.f64(t.heading_deg * kDegToRad);
    out.push_back({"/compass", compass.take()});
  }

  if (t.learner_out_rad_s) {
    CdrWriter l;
    l.count(1);  // one dimension: the two wheels
    l.str("wheel");
    l.u32(2);
    l.u32(2);
    l.u32(0);  // data_offset
    l.count(2);
    l.f64((*t.learner_out_rad_s)[0]);
    l.f64((*t.learner_out_rad_s)[1]);
    out.push_back({"/obms/learner_out", l.take()});
  }
  if (facts.battery && t.battery) out.push_back({std::string(kBatteryTopic), battery_state_cdr(*t.battery, unix_ns)});
  return out;
}

std::string battery_state_cdr(const proto::BatteryInfo& b, std::int64_t unix_ns) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  auto value = [](const std::optional<double>& v) { return v ? static_cast<float>(*v) : kNaN; };
  CdrWriter w;
  header(w, unix_ns, "base_link");
  w.f32(value(b.voltage_v));
  w.f32(value(b.temperature_c));
  w.f32(b.current_a ? static_cast<float>(-*b.current_a) : kNaN);  // ROS: negative while discharging
  w.f32(kNaN);  // charge [A h]: telemetry has the fraction only
  w.f32(kNaN);  // capacity [A h]
  w.f32(kNaN);  // design_capacity [A h]
  w.f32(value(b.charge));
  std::uint8_t status = 0;  // UNKNOWN
  if (b.current_a) status = *b.current_a > 0 ? 2 : (*b.current_a < 0 ? 1 : 3);  // DISCHARGING, CHARGING, NOT_CHARGING
  w.u8(status);
  w.u8(b.level == "ok" ? 1 : (b.level == "fault" ? 5 : 0));  // GOOD, UNSPEC_FAILURE, UNKNOWN
  w.u8(0);  // technology UNKNOWN: telemetry does not say the chemistry
  w.u8(1);  // present
  w.count(0);  // cell_voltage
  w.count(0);  // cell_temperature
  w.str("");   // location
  w.str("");   // serial_number
  return w.take();
}

std::string compressed_image_cdr(std::string_view jpeg, std::int64_t unix_ns) {
  CdrWriter w;
  header(w, unix_ns, kCameraFrame);
  w.str("jpeg");
  w.count(jpeg.size());
  w.bytes(jpeg.data(), jpeg.size());
  return w.take();
}

std::string camera_info_cdr(const CameraFacts& c, std::int64_t unix_ns) {
  CdrWriter w;
  header(w, unix_ns, kCameraFrame);
  w.u32(c.height);
  w.u32(c.width);
  w.str("plumb_bob");
  w.count(5);
  for (int i = 0; i < 5; ++i) w.f64(0.0);  // no distortion
  for (double k : {c.fx_px, 0.0, c.cx_px, 0.0, c.fy_px, c.cy_px, 0.0, 0.0, 1.0}) w.f64(k);
  for (double r : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) w.f64(r);
  for (double p : {c.fx_px, 0.0, c.cx_px, 0.0, 0.0, c.fy_px, c.cy_px, 0.0, 0.0, 0.0, 1.0, 0.0}) w.f64(p);
  w.u32(0);  // binning_x: none
  w.u32(0);  // binning_y
  for (int i = 0; i < 4; ++i) w.u32(0);  // roi: the whole image
  w.u8(0);   // roi.do_rectify
  return w.take();
}

std::string participant_entities_info_cdr(const Gid& participant, const std::vector<NodeEntities>& nodes) {
  CdrWriter w;
  w.bytes(participant.data(), participant.size());
  w.count(nodes.size());
  for (const NodeEntities& n : nodes) {
    w.str(n.node_namespace);
    w.str(n.node_name);
    w.count(n.readers.size());
    for (const Gid& g : n.readers) w.bytes(g.data(), g.size());
    w.count(n.writers.size());
    for (const Gid& g : n.writers) w.bytes(g.data(), g.size());
  }
  return w.take();
}

Message static_tf_message(const Facts& facts, std::int64_t unix_ns) {
  CdrWriter w;
  const auto& sonars = facts.robot.sonars;
  w.count(sonars.size());
  for (std::size_t i = 0; i < sonars.size(); ++i) {
    // On the body's edge, pointing outwards: a Range's x axis is its beam.
    const double a = sonars[i].angle_deg * kDegToRad;
    const double r = facts.robot.body_radius_m;
    transform_stamped(w, unix_ns, "base_link", sonar_frame(i), Planar{r * std::cos(a), r * std::sin(a), a}, 0.1);
  }
  return {"/tf_static", w.take()};
}

Message mode_message(std::string_view mode) {
  CdrWriter w;
  w.str(mode);
  return {"/obms/mode", w.take()};
}

std::string msg_definition(std::string_view ros_type) {
  const auto it = definitions().find(ros_type);
  if (it == definitions().end()) return {};
  std::string out = it->second.text;
  std::vector<std::string> order;
  std::set<std::string, std::less<>> seen;
  collect_uses(ros_type, order, seen);
  for (const std::string& u : order) {
    // Named as the field types name it (pkg/Type): how readers match them.
    std::string name = u;
    if (const auto p = name.find("/msg/"); p != std::string::npos) name.replace(p, 5, "/");
    out += std::string(80, '=') + "\nMSG: " + name + "\n" + definitions().at(u).text;
  }
  return out;
}

bool decode_twist(std::string_view cdr, Twist& out, std::string& error) {
  CdrReader r(cdr);
  if (!r.header(error)) return false;
  double* fields[] = {&out.linear_x, &out.linear_y, &out.linear_z, &out.angular_x, &out.angular_y, &out.angular_z};
  for (double* f : fields) {
    if (!r.f64(*f, error)) return false;
    if (!std::isfinite(*f)) {
      error = "a Twist field is not a finite number";
      return false;
    }
  }
  return true;
}

}  // namespace ros2
