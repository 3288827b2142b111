#pragma once
// Typed topics over the idlc-generated C structs of idl/teleop.idl.
#include <string>
#include <string_view>

#include "teleop.h"
#include "teleop/dds/participant.hpp"

namespace teleop::dds {

/// Maps a generated C type to its descriptor and default topic name. Specialized below for the
/// three topics; a new IDL type needs one more specialization.
template <class T>
struct TopicTraits;

template <>
struct TopicTraits<teleop_msg_State> {
  static const dds_topic_descriptor_t* descriptor() noexcept { return &teleop_msg_State_desc; }
  static constexpr std::string_view default_name = "teleop_State";
};
template <>
struct TopicTraits<teleop_msg_Control> {
  static const dds_topic_descriptor_t* descriptor() noexcept { return &teleop_msg_Control_desc; }
  static constexpr std::string_view default_name = "teleop_Control";
};
template <>
struct TopicTraits<teleop_msg_NetemStats> {
  static const dds_topic_descriptor_t* descriptor() noexcept { return &teleop_msg_NetemStats_desc; }
  static constexpr std::string_view default_name = "teleop_NetemStats";
};

/// Creates the topic on `pp`; throws std::runtime_error on failure.
dds_entity_t create_topic(const Participant& pp, const dds_topic_descriptor_t* desc, std::string_view name);

template <class T>
class Topic {
 public:
  explicit Topic(const Participant& pp, std::string_view name = TopicTraits<T>::default_name)
      : topic_(create_topic(pp, TopicTraits<T>::descriptor(), name)), name_(name) {}

  dds_entity_t handle() const noexcept { return topic_.get(); }
  const std::string& name() const noexcept { return name_; }

 private:
  Entity topic_;
  std::string name_;
};

}  // namespace teleop::dds
