#include "teleop/hw/can/drive_server.hpp"

#include "teleop/core/error.hpp"
#include "teleop/core/time.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <stdexcept>
#include <poll.h>
#include <sys/mman.h>
#include <unistd.h>

namespace teleop::hw::can {

namespace {
// The file's layout (native byte order: the file never leaves the machine).
constexpr std::uint64_t kStateMagic = 0x54454c45434e4456ull;  // "TELECNDV"
constexpr std::uint32_t kStateVersion = 1;
constexpr int kMaxDrives = 127;
struct DriveRecord {
  std::int32_t node, state;
  std::uint16_t error_code, rpdo_timeout_ms;
  std::uint8_t monitor_armed, pad[3];
};
struct StateRecord {
  std::uint64_t magic;
  std::uint32_t version, count;
  std::uint64_t seq;  // odd while a store is under way
  std::int64_t t_ns;
  double position_rad[2];
  DriveRecord drives[kMaxDrives];
};
}  // namespace

namespace {

// "NODE_ID[:JOINT]" (integers, nothing after them); the joint defaults to `position`.
SimDriveParams parse_node_flag(const std::string& s, std::size_t position) {
  SimDriveParams p;
  const auto colon = s.find(':');
  try {
    std::size_t used = 0;
    p.node = std::stoi(s.substr(0, colon), &used);
    if (used != (colon == std::string::npos ? s.size() : colon)) throw std::invalid_argument("trailing text");
    p.joint = static_cast<int>(position);
    if (colon != std::string::npos) {
      p.joint = std::stoi(s.substr(colon + 1), &used);
      if (used != s.size() - colon - 1) throw std::invalid_argument("trailing text");
    }
  } catch (const std::exception&) {
    throw core::ConfigError("--node '" + s + "': expected NODE_ID[:JOINT] (integers, e.g. 1:0)");
  }
  if (p.node < 1 || p.node > 127) {
    throw core::ConfigError("--node '" + s + "': node id " + std::to_string(p.node) + " is outside 1..127");
  }
  if (p.joint < 0 || p.joint > 1) {
    throw core::ConfigError("--node '" + s + "': joint " + std::to_string(p.joint) + " is outside 0..1 (the SCARA has two)");
  }
  return p;
}

std::uint16_t parse_emcy_code(const std::string& text) {
  try {
    std::size_t used = 0;
    const unsigned long code = std::stoul(text, &used, 0);
    if (used != text.size() || code > 0xFFFF || code == 0) throw std::out_of_range("range");
    return static_cast<std::uint16_t>(code);
  } catch (const std::exception&) {
    throw core::ConfigError("--emcy-code '" + text + "': expected a code 0x0001..0xFFFF (e.g. 0x2310)");
  }
}

}  // namespace

std::vector<SimDriveParams> drive_params(const DriveBusFlags& flags) {
  if (flags.nodes.empty()) throw core::ConfigError("--node: at least one drive is needed");
  std::vector<SimDriveParams> drives;
  for (std::size_t i = 0; i < flags.nodes.size(); ++i) {
    SimDriveParams p = parse_node_flag(flags.nodes[i], i);
    p.counts_per_rad = flags.counts_per_rad;
    p.rated_torque_Nm = flags.rated_torque_Nm;
    p.kp_Nm_per_rad = flags.kp_Nm_per_rad;
    p.kd_Nm_s_per_rad = flags.kd_Nm_s_per_rad;
    drives.push_back(p);
  }
  const int fault_node = flags.fault_node == 0 ? drives.front().node : flags.fault_node;
  bool found = false;
  for (auto& d : drives) {
    if (d.node != fault_node) continue;
    found = true;
    d.faults.emcy_at_s = flags.emcy_at_s;
    d.faults.stop_heartbeat_at_s = flags.stop_heartbeat_at_s;
    d.faults.silent_at_s = flags.silent_at_s;
    d.faults.emcy_code = parse_emcy_code(flags.emcy_code);
  }
  if (!found) throw core::ConfigError("--fault-node " + std::to_string(fault_node) + " is not one of the --node ids");
  return drives;
}

plant::ScaraParams drive_arm_params() {
  plant::ScaraParams p;
  p.motor.input_delay_s = 0.0;  // the drive's own PWM: no DAQ path in between
  p.motor.current_sensor_delay_s = 0.0;
  p.dac_bits = 0;
  // 0.5 ms RK4 sub-steps (the drive's loops run at 2 kHz): h·|λ| ≤ 0.1 for the current loop's
  // (Ra + Kc)/La = 192 rad/s, and 5x cheaper than 0.1 ms — the emulated VM has little CPU to spare.
  p.substep_s = 5e-4;
  return p;
}

DriveStateFile::DriveStateFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw core::ConfigError("--state-file " + path + ": " + std::strerror(errno));
  size_ = sizeof(StateRecord);
  struct FdGuard {
    int fd;
    ~FdGuard() { ::close(fd); }  // the mapping stays valid without the descriptor
  } guard{fd};
  if (::ftruncate(fd, static_cast<off_t>(size_)) != 0) {
    throw core::ConfigError("--state-file " + path + ": " + std::strerror(errno));
  }
  void* m = ::mmap(nullptr, size_, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  if (m == MAP_FAILED) throw core::ConfigError("--state-file " + path + ": mmap: " + std::strerror(errno));
  map_ = m;
}

DriveStateFile::~DriveStateFile() {
  if (map_) ::munmap(map_, size_);
}

std::optional<SimBusSnapshot> DriveStateFile::load() const {
  StateRecord r;
  std::memcpy(&r, map_, sizeof r);
  if (r.magic != kStateMagic || r.version != kStateVersion || r.count > kMaxDrives || (r.seq & 1u)) return std::nullopt;
  SimBusSnapshot s;
  s.t_ns = r.t_ns;
  s.position_rad = {r.position_rad[0], r.position_rad[1]};
  for (std::uint32_t i = 0; i < r.count; ++i) {
    const DriveRecord& d = r.drives[i];
    SimDriveSnapshot x;
    x.node = d.node;
    x.state = static_cast<cia402::State>(d.state);
    x.error_code = d.error_code;
    x.rpdo_timeout_ms = d.rpdo_timeout_ms;
    x.monitor_armed = d.monitor_armed != 0;
    s.drives.push_back(x);
  }
  return s;
}

void DriveStateFile::store(const SimBusSnapshot& s) {
  auto* r = static_cast<StateRecord*>(map_);
  const std::uint64_t seq = r->magic == kStateMagic ? r->seq : 0;
  r->seq = seq | 1u;  // a process killed in the middle leaves an odd count: load() ignores the record
  std::atomic_signal_fence(std::memory_order_seq_cst);
  r->magic = kStateMagic;
  r->version = kStateVersion;
  r->count = static_cast<std::uint32_t>(std::min<std::size_t>(s.drives.size(), kMaxDrives));
  r->t_ns = s.t_ns;
  r->position_rad[0] = s.position_rad[0];
  r->position_rad[1] = s.position_rad[1];
  for (std::uint32_t i = 0; i < r->count; ++i) {
    const SimDriveSnapshot& d = s.drives[i];
    r->drives[i] = DriveRecord{d.node, static_cast<std::int32_t>(d.state), d.error_code, d.rpdo_timeout_ms,
                               static_cast<std::uint8_t>(d.monitor_armed ? 1 : 0), {0, 0, 0}};
  }
  std::atomic_signal_fence(std::memory_order_seq_cst);
  r->seq = (seq | 1u) + 1u;
}

namespace {

// Sends the queued frames (and clears the queue); a failing socket sets io_error.
void send_all(SocketCan& socket, std::vector<Frame>& out, ServeStats& st, bool& io_error) {
  for (const Frame& f : out) {
    const IoStatus s = socket.send(f);
    if (s == IoStatus::Ok) {
      ++st.tx;
    } else {
      ++st.tx_failed;
      if (s == IoStatus::Down || s == IoStatus::Error) io_error = true;
    }
  }
  out.clear();
}

// Hands every frame waiting on the socket (at most 1024) to the drives, answering each at once.
void drain(SocketCan& socket, SimDriveBus& drives, std::vector<Frame>& out, ServeStats& st, bool& io_error) {
  for (int i = 0; i < 1024; ++i) {  // bounded drain
    Frame f;
    const IoStatus s = socket.receive(f);
    if (s == IoStatus::WouldBlock) break;
    if (s == IoStatus::Truncated) {
      ++st.rx_truncated;
      continue;
    }
    if (s != IoStatus::Ok) {
      io_error = true;
      break;
    }
    ++st.rx;
    if (f.error) {
      ++st.error_frames;
      continue;
    }
    drives.on_frame(f, core::mono_ns(), out);
    send_all(socket, out, st, io_error);  // answer SDOs and SYNCs at once
  }
}

}  // namespace

ServeStats serve_drives(SocketCan& socket, SimDriveBus& drives, const ServeOptions& opt, bool& io_error) {
  ServeStats st;
  io_error = false;
  std::vector<Frame> out;
  out.reserve(64);
  const std::int64_t t0 = core::mono_ns();
  const std::int64_t end = opt.duration_s > 0 ? t0 + core::s_to_ns(opt.duration_s) : INT64_MAX;
  const std::optional<SimBusSnapshot> before = opt.state ? opt.state->load() : std::nullopt;
  if (before) {
    drives.power_on(t0, *before, out);
  } else {
    drives.power_on(t0, out);
  }
  send_all(socket, out, st, io_error);
  if (opt.state) opt.state->store(drives.snapshot());
  pollfd fds[2] = {{socket.fd(), POLLIN, 0}, {opt.stop_fd, POLLIN, 0}};
  const nfds_t nfds = opt.stop_fd >= 0 ? 2 : 1;
  while (!io_error) {
    const std::int64_t now0 = core::mono_ns();
    if (now0 >= end) break;
    const timespec ts = core::to_timespec(std::min<std::int64_t>(1'000'000, end - now0));  // plant + heartbeats ≥ 1 kHz
    const int r = ::ppoll(fds, nfds, &ts, nullptr);
    if (r < 0 && errno != EINTR) {
      io_error = true;
      break;
    }
    if (nfds == 2 && r > 0 && (fds[1].revents & POLLIN)) break;
    drain(socket, drives, out, st, io_error);
    drives.poll(core::mono_ns(), out);
    send_all(socket, out, st, io_error);
    if (opt.state) opt.state->store(drives.snapshot());
  }
  st.seconds = core::ns_to_s(core::mono_ns() - t0);
  return st;
}

}  // namespace teleop::hw::can
