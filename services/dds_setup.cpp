#include "services/dds_setup.h"

#include <cstdlib>
#include <memory>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include "plant/error.h"

namespace phevsim::services {
namespace edds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {
constexpr const char* kDefaultXmlProfile = "phevsim_participant";
constexpr uint32_t kNsPerMs = 1000000;

eprosima::fastrtps::Duration_t from_ms(int64_t ms) {
  return eprosima::fastrtps::Duration_t(static_cast<int32_t>(ms / 1000), static_cast<uint32_t>(ms % 1000) * kNsPerMs);
}

edds::DomainParticipantQos loopback_participant_qos(const std::string& name) {
  edds::DomainParticipantQos qos = edds::PARTICIPANT_QOS_DEFAULT;
  qos.name(name);
  // Only the host: shared memory, and UDPv4 on the loopback interface alone (also
  // where multicast discovery may go: never a real interface).
  qos.transport().use_builtin_transports = false;
  auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
  shm->segment_size(kSharedMemorySegment_bytes);
  shm->port_queue_capacity(kSharedMemoryPortQueue);
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList.emplace_back("127.0.0.1");
  udp->maxInitialPeersRange = kMaxLocalParticipants;
  qos.transport().user_transports.push_back(shm);
  qos.transport().user_transports.push_back(udp);
  // Discovery by unicast to the well-known ports on 127.0.0.1 (port 0: Fast DDS
  // fills in the ports of participant ids 0 .. maxInitialPeersRange-1).
  rtps::Locator_t peer;
  peer.kind = LOCATOR_KIND_UDPv4;
  rtps::IPLocator::setIPv4(peer, 127, 0, 0, 1);
  peer.port = 0;
  qos.wire_protocol().builtin.initialPeersList.push_back(peer);
  qos.wire_protocol().builtin.discovery_config.leaseDuration = from_ms(kLeaseDuration_ms);
  qos.wire_protocol().builtin.discovery_config.leaseDuration_announcementperiod = from_ms(kLeaseAnnouncement_ms);
  return qos;
}

void size_limits(eprosima::fastdds::dds::ResourceLimitsQosPolicy& limits, int32_t per_instance) {
  limits.max_instances = kMaxScenarios;
  limits.max_samples_per_instance = per_instance;
  limits.max_samples = kMaxScenarios * per_instance;  // Fast DDS: >= max_instances x per instance
  limits.allocated_samples = per_instance * 4;
}

template <typename Qos>
void common_qos(Qos& qos, TopicKind kind) {
  qos.reliability().kind = edds::RELIABLE_RELIABILITY_QOS;
  qos.reliability().max_blocking_time = from_ms(static_cast<int64_t>(kBlockingTimeLimit_s) * 1000);
  qos.data_sharing().off();  // keyed types skip it anyway (DESIGN §6)
  switch (kind) {
    case TopicKind::kStep:
      qos.durability().kind = edds::VOLATILE_DURABILITY_QOS;
      qos.history().kind = edds::KEEP_LAST_HISTORY_QOS;
      qos.history().depth = kStepDepth;
      size_limits(qos.resource_limits(), kStepDepth);
      break;
    case TopicKind::kLog:
      qos.durability().kind = edds::VOLATILE_DURABILITY_QOS;
      qos.history().kind = edds::KEEP_ALL_HISTORY_QOS;
      size_limits(qos.resource_limits(), kStepDoneBacklog);
      break;
    case TopicKind::kBatch:
      qos.durability().kind = edds::VOLATILE_DURABILITY_QOS;
      qos.history().kind = edds::KEEP_ALL_HISTORY_QOS;
      size_limits(qos.resource_limits(), kBatchBacklog);
      break;
    case TopicKind::kState:
      qos.durability().kind = edds::TRANSIENT_LOCAL_DURABILITY_QOS;
      qos.history().kind = edds::KEEP_LAST_HISTORY_QOS;
      qos.history().depth = kStateDepth;
      size_limits(qos.resource_limits(), kStateDepth);
      break;
  }
}
}  // namespace

int resolve_domain_id(const std::string& flag) {
  std::string text = flag;
  const char* source = "--domain";
  if (text.empty()) {
    const char* env = std::getenv("PHEVSIM_DDS_DOMAIN");
    if (env == nullptr || *env == '\0') return 0;
    text = env;
    source = "PHEVSIM_DDS_DOMAIN";
  }
  char* end = nullptr;
  const long value = std::strtol(text.c_str(), &end, 10);
  if (end == text.c_str() || *end != '\0' || value < 0 || value > kMaxDomainId) {
    throw Error(ErrorCode::kConfig, std::string(source) + " = '" + text + "': a DDS domain id is an integer in 0.." +
                                        std::to_string(kMaxDomainId));
  }
  return static_cast<int>(value);
}

std::string participant_name(const std::string& role, const std::string& group) {
  return "phevsim-" + role + "@" + group;
}

edds::DomainParticipant* create_participant(int domain_id, const std::string& name,
                                            edds::DomainParticipantListener* listener) {
  auto* factory = edds::DomainParticipantFactory::get_instance();
  edds::DomainParticipantQos qos = loopback_participant_qos(name);
  if (const char* xml = std::getenv("PHEVSIM_DDS_XML"); xml != nullptr && *xml != '\0') {
    const char* profile = std::getenv("PHEVSIM_DDS_PROFILE");
    const std::string profile_name = profile != nullptr && *profile != '\0' ? profile : kDefaultXmlProfile;
    if (factory->load_XML_profiles_file(xml) != ReturnCode_t::RETCODE_OK) {
      throw Error(ErrorCode::kConfig, std::string(xml) + ": PHEVSIM_DDS_XML is not a valid Fast DDS profiles file");
    }
    if (factory->get_participant_qos_from_profile(profile_name, qos) != ReturnCode_t::RETCODE_OK) {
      throw Error(ErrorCode::kConfig, std::string(xml) + ": no participant profile '" + profile_name + "'");
    }
    qos.name(name);
  }
  edds::DomainParticipant* p =
      factory->create_participant(domain_id, qos, listener, edds::StatusMask::none());
  if (p == nullptr) {
    throw Error(ErrorCode::kRuntime, "DDS: cannot create a participant on domain " + std::to_string(domain_id));
  }
  return p;
}

void destroy_participant(edds::DomainParticipant* participant) {
  if (participant == nullptr) return;
  participant->delete_contained_entities();
  edds::DomainParticipantFactory::get_instance()->delete_participant(participant);
}

edds::DataWriterQos writer_qos(TopicKind kind) {
  edds::DataWriterQos qos = edds::DATAWRITER_QOS_DEFAULT;
  common_qos(qos, kind);
  qos.reliable_writer_qos().times.heartbeatPeriod =
      from_ms(kind == TopicKind::kBatch ? kBatchHeartbeatPeriod_ms : kHeartbeatPeriod_ms);
  return qos;
}

edds::DataReaderQos reader_qos(TopicKind kind) {
  edds::DataReaderQos qos = edds::DATAREADER_QOS_DEFAULT;
  common_qos(qos, kind);
  return qos;
}

edds::DataReaderQos monitor_reader_qos(TopicKind kind) {
  edds::DataReaderQos qos = reader_qos(kind);
  if (kind == TopicKind::kState) return qos;
  qos.reliability().kind = edds::BEST_EFFORT_RELIABILITY_QOS;
  qos.history().kind = edds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = kStepDepth;
  size_limits(qos.resource_limits(), kStepDepth);
  return qos;
}

}  // namespace phevsim::services
