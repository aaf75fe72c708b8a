// The Publisher on Fast DDS 2.9 (Debian 12's libfastrtps). Every Fast DDS
// header stays in this file (CI build time: they are heavy).
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>

#include <atomic>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "ros2/publisher.hpp"

namespace ros2 {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

// A type whose sample is its serialised bytes (a std::string holding the
// encapsulation header and the CDR body, ros2/messages.hpp): Fast DDS only
// needs the type's name to match ROS 2's, and the bytes.
class SerializedType final : public dds::TopicDataType {
 public:
  explicit SerializedType(const std::string& name) {
    setName(name.c_str());
    m_typeSize = 1024;  // a first guess for the payload pool; larger samples reallocate
    m_isGetKeyDefined = false;
    // ROS 2's rmw sends no XTypes type object either: match by name.
    auto_fill_type_object(false);
    auto_fill_type_information(false);
  }
  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    const auto* bytes = static_cast<const std::string*>(data);
    if (bytes->size() < 4) return false;
    if (payload->max_size < bytes->size()) payload->reserve(static_cast<std::uint32_t>(bytes->size()));
    std::memcpy(payload->data, bytes->data(), bytes->size());
    payload->length = static_cast<std::uint32_t>(bytes->size());
    payload->encapsulation = CDR_LE;
    return true;
  }
  bool deserialize(rtps::SerializedPayload_t* payload, void* data) override {
    static_cast<std::string*>(data)->assign(reinterpret_cast<const char*>(payload->data), payload->length);
    return true;
  }
  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<std::uint32_t>(static_cast<const std::string*>(data)->size()); };
  }
  void* createData() override { return new std::string(); }
  void deleteData(void* data) override { delete static_cast<std::string*>(data); }
  bool getKey(void*, rtps::InstanceHandle_t*, bool) override { return false; }
};

dds::DataWriterQos writer_qos(dds::Publisher& pub, Qos q) {
  dds::DataWriterQos qos = pub.get_default_datawriter_qos();
  qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  qos.durability().kind = dds::VOLATILE_DURABILITY_QOS;
  qos.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  switch (q) {
    case Qos::sensor_data:
      qos.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
      qos.history().depth = 5;
      break;
    case Qos::reliable:
      qos.history().depth = 10;
      break;
    case Qos::tf:
      qos.history().depth = 100;
      break;
    case Qos::latched:
      qos.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      qos.history().depth = 1;
      break;
  }
  // Writes return at once; Fast DDS's own thread sends (as rmw_fastrtps).
  if (q != Qos::latched) qos.publish_mode().kind = dds::ASYNCHRONOUS_PUBLISH_MODE;
  // A reliable writer whose history is full of unacknowledged samples waits
  // at most this long in write(); on this thread, never the loop's.
  qos.reliability().max_blocking_time = eprosima::fastrtps::Duration_t(0, 50000000);
  return qos;
}

// A DDS GUID as rmw_fastrtps makes a GID of it: the 12-byte prefix, the
// 4-byte entity id, zeros to 24 bytes.
Gid gid_of(const rtps::GUID_t& guid) {
  Gid g{};
  std::memcpy(g.data(), guid.guidPrefix.value, 12);
  std::memcpy(g.data() + 12, guid.entityId.value, 4);
  return g;
}

// The image writer's matched readers are the camera's DDS viewers.
class ImageDemandListener final : public dds::DataWriterListener {
 public:
  explicit ImageDemandListener(std::function<void(std::size_t)> f) : f_(std::move(f)) {}
  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& info) override {
    if (f_) f_(static_cast<std::size_t>(std::max(0, info.current_count)));
  }

 private:
  std::function<void(std::size_t)> f_;
};

class FastDdsPublisher;

class CmdVelListener final : public dds::DataReaderListener {
 public:
  explicit CmdVelListener(std::function<void(const Twist&)> f) : f_(std::move(f)) {}
  void on_data_available(dds::DataReader* reader) override {
    std::string bytes;
    dds::SampleInfo info;
    while (reader->take_next_sample(&bytes, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      Twist t;
      std::string error;
      if (decode_twist(bytes, t, error)) {
        f_(t);
      } else {
        ++bad_;
      }
    }
  }
  std::atomic<std::uint64_t> bad_{0};

 private:
  std::function<void(const Twist&)> f_;
};

class FastDdsPublisher final : public Publisher {
 public:
  FastDdsPublisher(PublisherOptions options, Facts facts, std::int64_t unix_ns_at_zero)
      : options_(std::move(options)), facts_(std::move(facts)), unix_zero_(unix_ns_at_zero) {}

  ~FastDdsPublisher() override {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
    if (participant_ != nullptr) {
      participant_->delete_contained_entities();
      dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
    }
  }

  common::Result<void> open() {
    auto* factory = dds::DomainParticipantFactory::get_instance();
    dds::DomainParticipantQos pqos = factory->get_default_participant_qos();
    pqos.name("obms");
    // rmw_fastrtps announces the participant's security enclave in its
    // USER_DATA; ROS 2's graph reads it with the node list.
    const std::string enclave = "enclave=/;";
    pqos.user_data().data_vec(std::vector<rtps::octet>(enclave.begin(), enclave.end()));
    if (!options_.interfaces.empty()) {
      // Only the configured addresses: UDPv4 restricted to them, no shared
      // memory (which would reach every process on this host regardless).
      auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
      udp->interfaceWhiteList = options_.interfaces;
      pqos.transport().use_builtin_transports = false;
      pqos.transport().user_transports.push_back(udp);
    }
    participant_ = factory->create_participant(static_cast<dds::DomainId_t>(options_.domain_id), pqos);
    if (participant_ == nullptr) {
      return common::fail("ros2", "cannot create the DDS participant on domain " + std::to_string(options_.domain_id));
    }
    publisher_ = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
    if (publisher_ == nullptr) return common::fail("ros2", "cannot create the DDS publisher");
    for (const Topic& t : topics(facts_)) {
      COMMON_TRY(add_writer(t));
    }
    if (options_.on_cmd_vel) COMMON_TRY(add_cmd_vel());
    COMMON_TRY(announce_node());
    // The sonar frames do not move: /tf_static once, latched.
    write(static_tf_message(facts_, unix_zero_));
    thread_ = std::thread([this] { run(); });
    return {};
  }

  void on_tick(const proto::Telemetry& t) override {
    {
      std::lock_guard lock(mutex_);
      if (queue_.size() >= std::max<std::size_t>(1, options_.queue_ticks)) {
        queue_.pop_front();  // the DDS side is behind: the newest state matters
        ++dropped_;
      }
      queue_.push_back(t);
    }
    wake_.notify_one();
  }
  void on_camera_frame(double capture_t_s, std::shared_ptr<const std::string> jpeg) override {
    if (!facts_.camera || !jpeg) return;
    {
      std::lock_guard lock(mutex_);
      if (frame_) ++dropped_frames_;  // not yet written: the newer picture matters
      frame_ = Frame{capture_t_s, std::move(jpeg)};
    }
    wake_.notify_one();
  }
  std::uint64_t dropped_ticks() const override {
    std::lock_guard lock(mutex_);
    return dropped_;
  }
  std::uint64_t written() const override { return written_.load(); }

 private:
  common::Result<void> register_type(const std::string& type_name) {
    if (types_.find(type_name) != types_.end()) return {};
    dds::TypeSupport ts(new SerializedType(type_name));
    if (ts.register_type(participant_) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      return common::fail("ros2", "cannot register the DDS type " + type_name);
    }
    types_.emplace(type_name, ts);
    return {};
  }

  // ros_discovery_info (rmw_dds_common's graph): this participant's GID and
  // one node with its writers and readers, as rmw publishes it: reliable,
  // transient local, keep last 1, so a ROS 2 graph cache that starts later
  // still gets it; written once (the entities never change while obms runs).
  common::Result<void> announce_node() {
    const std::string type_name = dds_type(kDiscoveryType);
    COMMON_TRY(register_type(type_name));
    dds::Topic* topic = participant_->create_topic(std::string(kDiscoveryTopic), type_name, dds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr) return common::fail("ros2", "cannot create the DDS topic ros_discovery_info");
    dds::DataWriter* w = publisher_->create_datawriter(topic, writer_qos(*publisher_, Qos::latched));
    if (w == nullptr) return common::fail("ros2", "cannot create the DDS writer of ros_discovery_info");
    NodeEntities node{options_.node_namespace, options_.node_name, {}, {}};
    for (const auto& [name, writer] : writers_) node.writers.push_back(gid_of(writer->guid()));
    if (cmd_vel_reader_ != nullptr) node.readers.push_back(gid_of(cmd_vel_reader_->guid()));
    std::string bytes = participant_entities_info_cdr(gid_of(participant_->guid()), {node});
    if (!w->write(&bytes)) return common::fail("ros2", "cannot write ros_discovery_info");
    return {};
  }

  common::Result<void> add_writer(const Topic& t) {
    const std::string type_name = dds_type(t.type);
    COMMON_TRY(register_type(type_name));
    dds::Topic* topic = participant_->create_topic(dds_topic(t.name), type_name, dds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr) return common::fail("ros2", "cannot create the DDS topic " + dds_topic(t.name));
    dds::DataWriterListener* listener = nullptr;
    if (t.name == kImageTopic && options_.on_camera_demand) {
      image_listener_ = std::make_unique<ImageDemandListener>(options_.on_camera_demand);
      listener = image_listener_.get();
    }
    dds::DataWriter* w = publisher_->create_datawriter(
        topic, writer_qos(*publisher_, t.qos), listener,
        listener != nullptr ? dds::StatusMask::publication_matched() : dds::StatusMask::none());
    if (w == nullptr) return common::fail("ros2", "cannot create the DDS writer of " + t.name);
    writers_.emplace(t.name, w);
    return {};
  }

  common::Result<void> add_cmd_vel() {
    const std::string type_name = dds_type("geometry_msgs/msg/Twist");
    COMMON_TRY(register_type(type_name));
    dds::Topic* topic = participant_->create_topic(dds_topic("/cmd_vel"), type_name, dds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr) return common::fail("ros2", "cannot create the DDS topic rt/cmd_vel");
    subscriber_ = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
    if (subscriber_ == nullptr) return common::fail("ros2", "cannot create the DDS subscriber");
    dds::DataReaderQos qos = subscriber_->get_default_datareader_qos();
    // Best effort accepts both kinds of writer (teleop_twist_* publish reliable).
    qos.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
    qos.durability().kind = dds::VOLATILE_DURABILITY_QOS;
    qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = 10;
    cmd_vel_listener_ = std::make_unique<CmdVelListener>(options_.on_cmd_vel);
    cmd_vel_reader_ = subscriber_->create_datareader(topic, qos, cmd_vel_listener_.get());
    if (cmd_vel_reader_ == nullptr) return common::fail("ros2", "cannot create the DDS reader of /cmd_vel");
    return {};
  }

  void write(const Message& m) { write(m.topic, m.cdr); }
  void write(std::string_view topic, std::string bytes) {
    const auto it = writers_.find(topic);
    if (it == writers_.end()) return;
    if (it->second->write(&bytes)) written_.fetch_add(1);
  }

  void run() {
    std::string last_mode;
    for (;;) {
      std::deque<proto::Telemetry> ticks;
      std::optional<Frame> frame;
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [this] { return stopping_ || !queue_.empty() || frame_; });
        if (stopping_) return;
        ticks.swap(queue_);
        frame.swap(frame_);
      }
      if (frame) {
        const std::int64_t stamp = unix_ns_of(frame->t_s, unix_zero_);
        write(kImageTopic, compressed_image_cdr(*frame->jpeg, stamp));
        write(kCameraInfoTopic, camera_info_cdr(*facts_.camera, stamp));
      }
      for (const proto::Telemetry& t : ticks) {
        for (const Message& m : tick_messages(t, facts_, unix_ns_of(t.t_s, unix_zero_))) write(m);
        if (t.mode != last_mode) {
          last_mode = t.mode;
          write(mode_message(t.mode));
        }
      }
    }
  }

  PublisherOptions options_;
  Facts facts_;
  std::int64_t unix_zero_;
  dds::DomainParticipant* participant_ = nullptr;
  dds::Publisher* publisher_ = nullptr;
  dds::Subscriber* subscriber_ = nullptr;
  std::unique_ptr<CmdVelListener> cmd_vel_listener_;
  dds::DataReader* cmd_vel_reader_ = nullptr;
  std::unique_ptr<ImageDemandListener> image_listener_;
  std::map<std::string, dds::TypeSupport> types_;
  std::map<std::string, dds::DataWriter*, std::less<>> writers_;  ///< by ROS topic name
  std::atomic<std::uint64_t> written_{0};
  mutable std::mutex mutex_;  ///< guards the members below
  std::condition_variable wake_;
  std::deque<proto::Telemetry> queue_;
  struct Frame {
    double t_s;
    std::shared_ptr<const std::string> jpeg;
  };
  std::optional<Frame> frame_;  ///< the newest camera frame not yet written
  std::uint64_t dropped_ = 0;
  std::uint64_t dropped_frames_ = 0;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace

bool available() noexcept { return true; }

common::Result<std::unique_ptr<Publisher>> Publisher::create(PublisherOptions options, Facts facts,
                                                             std::int64_t unix_ns_at_zero) {
  if (options.domain_id < 0 || options.domain_id > 232) {
    return common::fail("ros2", "domain id " + std::to_string(options.domain_id) + " is outside 0..232");
  }
  auto p = std::make_unique<FastDdsPublisher>(std::move(options), std::move(facts), unix_ns_at_zero);
  COMMON_TRY(p->open());
  return std::unique_ptr<Publisher>(std::move(p));
}

}  // namespace ros2
