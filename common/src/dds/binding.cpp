#include "teleop/dds/binding.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace teleop::dds {

std::string bind_device_of(std::string_view config_xml) {
  const auto at = config_xml.find(kBindDeviceMarker);
  if (at == std::string_view::npos) return {};
  const auto start = at + kBindDeviceMarker.size();
  const auto end = config_xml.find(" -->", start);
  if (end == std::string_view::npos) return {};
  return std::string(config_xml.substr(start, end - start));
}

std::string interface_name_for(const std::string& name_or_address) {
  if (name_or_address.empty()) return {};
  if (if_nametoindex(name_or_address.c_str()) != 0) return name_or_address;
  in_addr a4{};
  in6_addr a6{};
  const bool v4 = inet_pton(AF_INET, name_or_address.c_str(), &a4) == 1;
  const bool v6 = !v4 && inet_pton(AF_INET6, name_or_address.c_str(), &a6) == 1;
  if (!v4 && !v6) return {};
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return {};
  std::string found;
  for (ifaddrs* i = list; i != nullptr && found.empty(); i = i->ifa_next) {
    if (i->ifa_addr == nullptr || i->ifa_name == nullptr) continue;
    if (v4 && i->ifa_addr->sa_family == AF_INET &&
        reinterpret_cast<sockaddr_in*>(i->ifa_addr)->sin_addr.s_addr == a4.s_addr) {
      found = i->ifa_name;
    } else if (v6 && i->ifa_addr->sa_family == AF_INET6 &&
               std::memcmp(&reinterpret_cast<sockaddr_in6*>(i->ifa_addr)->sin6_addr, &a6, sizeof a6) == 0) {
      found = i->ifa_name;
    }
  }
  freeifaddrs(list);
  return found;
}

std::vector<int> wildcard_udp_sockets() {
  std::vector<int> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/fd", ec)) {
    int fd = -1;
    try {
      fd = std::stoi(e.path().filename().string());
    } catch (const std::exception&) {
      continue;
    }
    struct stat st{};
    if (fstat(fd, &st) != 0 || !S_ISSOCK(st.st_mode)) continue;
    int type = 0;
    socklen_t len = sizeof type;
    if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) != 0 || type != SOCK_DGRAM) continue;
    sockaddr_storage ss{};
    len = sizeof ss;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&ss), &len) != 0) continue;
    bool wildcard = false;
    if (ss.ss_family == AF_INET) {
      wildcard = reinterpret_cast<sockaddr_in*>(&ss)->sin_addr.s_addr == htonl(INADDR_ANY);
    } else if (ss.ss_family == AF_INET6) {
      wildcard = IN6_IS_ADDR_UNSPECIFIED(&reinterpret_cast<sockaddr_in6*>(&ss)->sin6_addr);
    }
    if (!wildcard) continue;
    char dev[IF_NAMESIZE + 1] = {};
    len = sizeof dev;
    if (getsockopt(fd, SOL_SOCKET, SO_BINDTODEVICE, dev, &len) == 0 && dev[0] != '\0') continue;  // already bound
    out.push_back(fd);
  }
  std::sort(out.begin(), out.end());
  return out;
}

BindResult bind_sockets_to_device(const std::vector<int>& fds, const std::string& device) {
  BindResult r;
  for (int fd : fds) {
    if (setsockopt(fd, SOL_SOCKET, SO_BINDTODEVICE, device.c_str(), static_cast<socklen_t>(device.size())) == 0) {
      ++r.bound;
    } else if (r.error.empty()) {
      r.error = "SO_BINDTODEVICE " + device + " on fd " + std::to_string(fd) + ": " + std::strerror(errno);
    }
  }
  return r;
}

}  // namespace teleop::dds
