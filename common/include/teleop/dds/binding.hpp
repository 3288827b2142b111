#pragma once
// Keeping a participant's receive sockets on one network interface.
//
// Measured with Cyclone DDS 0.10.2: with the interface pinned (General/Interfaces) Cyclone
// advertises and sends only on it, but it binds its unicast and multicast receive sockets to the
// wildcard address (ddsi_udp.c: bind_to_any for RECV_UC/RECV_MC; no option in 0.10), so a node
// pinned to lo still accepts datagrams that arrive on any other interface. SO_BINDTODEVICE on
// those sockets, right after Cyclone creates them, restricts them to the pinned device: a datagram
// from elsewhere then finds no socket (ICMP port unreachable), and `ss` shows them as
// 0.0.0.0%lo:PORT. Participant does this when the config XML carries the marker comment that
// cyclone_config_xml() writes for NetConfig::bind_device (kBindDeviceMarker).
//
// Caveat: Linux delivers datagrams that a host sends to one of its own addresses through lo, so
// binding to a non-loopback device breaks two nodes on one host talking over that device's
// address; the localhost profile (lo) has no such case, the others opt in (dds.bind_interface).
#include <string>
#include <string_view>
#include <vector>

namespace teleop::dds {

/// `<!-- teleop:bind-device=NAME -->`: the comment cyclone_config_xml() puts before <CycloneDDS>.
inline constexpr std::string_view kBindDeviceMarker = "<!-- teleop:bind-device=";

/// The device named by the marker in a config document; empty if there is none.
std::string bind_device_of(std::string_view config_xml);

/// The interface name for `name_or_address` ("lo", "eth0", "192.0.2.1"): an address is looked up
/// among this host's interfaces. Empty if no interface has that name or address.
std::string interface_name_for(const std::string& name_or_address);

/// File descriptors of this process's UDP sockets (IPv4/IPv6) bound to the wildcard address and
/// not yet bound to a device.
std::vector<int> wildcard_udp_sockets();

struct BindResult {
  int bound = 0;        ///< sockets now bound to the device
  std::string error;    ///< the first failure (e.g. EPERM without CAP_NET_RAW), empty if none
};
/// SO_BINDTODEVICE `device` on each of `fds`.
BindResult bind_sockets_to_device(const std::vector<int>& fds, const std::string& device);

}  // namespace teleop::dds
