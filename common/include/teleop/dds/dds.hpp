#pragma once
// Everything of teleop::dds in one include.
#include "teleop/dds/binding.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/convert.hpp"
#include "teleop/dds/domain.hpp"
#include "teleop/dds/endpoint.hpp"
#include "teleop/dds/participant.hpp"
#include "teleop/dds/qos.hpp"
#include "teleop/dds/security.hpp"
#include "teleop/dds/threads.hpp"
#include "teleop/dds/topic.hpp"
#include "teleop/dds/waitset.hpp"
