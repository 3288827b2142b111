// bench-can: CPU cost of one control cycle through hw::can::CanDevice (read() + write(): drain and
// decode the bus, CANopen/CiA 402 bookkeeping, RPDOs + SYNC) against a bare loop written by hand
// on a raw SocketCAN socket (read() struct can_frame until EAGAIN, pick the TPDO1 positions,
// write() the same RPDOs and the SYNC), on the same interface, against the same teleop-candrive
// process, in the same run. Both run at --rate-hz on absolute deadlines in alternating blocks
// (--block-ms), so load from other users hits both alike; a cycle's cost = CLOCK_MONOTONIC time
// from before the first socket call to after the last (sleep excluded); the first 20 cycles of
// every block are dropped (the other loop's backlog). Percentiles are exact over all samples.
// Needs a CAN interface (vcan0: run it in the VM, tests/system/vm-run.sh -- build/bin/bench-can);
// under QEMU TCG only the ratio means something, not the microseconds.
// Exit 1 when the adapter cannot enable the drives or the bare loop receives no TPDO.
#include <CLI/CLI.hpp>

#include "teleop/core/periodic_loop.hpp"
#include "teleop/core/stats.hpp"
#include "teleop/core/time.hpp"
#include "teleop/hw/can/can_device.hpp"

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <string>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace core = teleop::core;
namespace can = teleop::hw::can;

namespace {

struct Summary {
  double p50_us = 0, p99_us = 0, max_us = 0, rx_per_cycle = 0;
  std::size_t n = 0;
};

Summary summarize(const std::vector<double>& us, std::uint64_t rx) {
  Summary s;
  s.n = us.size();
  if (us.empty()) return s;
  const auto p = core::percentiles(us, std::vector<double>{0.5, 0.99, 1.0});
  s.p50_us = p[0];
  s.p99_us = p[1];
  s.max_us = p[2];
  s.rx_per_cycle = static_cast<double>(rx) / static_cast<double>(s.n);
  return s;
}

// The baseline's socket, opened the way a hand-written loop would (no library code).
int open_bare(const std::string& ifname) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK, CAN_RAW);
  if (fd < 0) return -1;
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, ifname.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
    ::close(fd);
    return -1;
  }
  // the adapter's receive filters: every object of nodes 1 and 2, NMT and SYNC (same traffic)
  can_filter f[4] = {{0x001, 0x07F}, {0x002, 0x07F}, {0x000, CAN_SFF_MASK}, {0x080, CAN_SFF_MASK}};
  ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, f, sizeof f);
  sockaddr_can a{};
  a.can_family = AF_CAN;
  a.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

pid_t spawn(const std::string& exe, const std::vector<std::string>& args) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv{const_cast<char*>(exe.c_str())};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(exe.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

std::string self_dir() {
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  std::string s(buf, static_cast<std::size_t>(n));
  return s.substr(0, s.rfind('/'));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench-can: CanDevice cycle cost vs a bare raw-socket read/write loop, same bus, same drives"};
  std::string iface = "vcan0";
  double seconds = 5.0, rate_hz = 1000.0;
  int block_ms = 500;
  bool json = false;
  app.add_option("--interface", iface, "CAN interface (a vcan inside the VM)")->capture_default_str();
  app.add_option("--seconds", seconds, "measured time per loop kind")->check(CLI::Range(0.5, 600.0))->capture_default_str();
  app.add_option("--rate-hz", rate_hz, "cycle (and SYNC) rate")->check(CLI::Range(10.0, 10000.0))->capture_default_str();
  app.add_option("--block-ms", block_ms, "alternation block")->check(CLI::Range(50, 60000))->capture_default_str();
  app.add_flag("--json", json, "end with one JSON line");
  CLI11_PARSE(app, argc, argv);

  const std::string drive_exe = self_dir() + "/teleop-candrive";
  const pid_t drive = spawn(drive_exe, {"--interface", iface, "--node", "1:0", "--node", "2:1", "--counts-per-rad", "1000",
                                        "--rated-torque-Nm", "2", "--quiet"});
  auto stop_drive = [drive] {
    if (drive > 0) {
      ::kill(drive, SIGTERM);
      int st = 0;
      ::waitpid(drive, &st, 0);
    }
  };
  can::CanDeviceParams p;
  p.interface = iface;
  p.nodes = {{1, 0, 1000.0, 2.0}, {2, 1, 1000.0, 2.0}};
  p.sync_period_ms = 1000.0 / rate_hz;
  p.heartbeat_ms = 100;
  p.heartbeat_timeout_factor = 5.0;  // the adapter is not serviced during the bare blocks
  p.sdo_timeout_ms = 200.0;
  p.start_timeout_ms = 5000.0;
  std::unique_ptr<can::CanDevice> dev;
  try {
    dev = std::make_unique<can::CanDevice>(p);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench-can: %s\n", e.what());
    stop_drive();
    return 1;
  }
  const auto period = static_cast<std::int64_t>(1e9 / rate_hz);
  core::Measurement m;
  core::Command hold;
  std::int64_t deadline = core::mono_ns();
  for (int i = 0; i < static_cast<int>(10 * rate_hz) && !dev->all_enabled(); ++i) {
    deadline += period;
    core::sleep_until_ns(deadline);
    dev->read(m);
    dev->write(hold);
  }
  if (!dev->all_enabled()) {
    std::fprintf(stderr, "bench-can: the adapter did not enable the drives (%s; %s): no measurement\n",
                 dev->describe().c_str(), dev->fault_cause().c_str());
    stop_drive();
    return 1;
  }
  const int bare = open_bare(iface);
  if (bare < 0) {
    std::fprintf(stderr, "bench-can: baseline socket on %s: %s\n", iface.c_str(), std::strerror(errno));
    stop_drive();
    return 1;
  }

  const auto total = static_cast<std::size_t>(seconds * rate_hz);
  const auto block = std::max<std::size_t>(30, static_cast<std::size_t>(block_ms * 1e-3 * rate_hz));
  std::vector<double> cost_p, cost_b;
  cost_p.reserve(total);
  cost_b.reserve(total);
  std::uint64_t rx_p = 0, rx_b = 0, overruns_p = 0, overruns_b = 0;
  std::int32_t pos[2] = {0, 0};
  const std::uint64_t faults0 = dev->counters().faults;
  std::size_t done_p = 0, done_b = 0;
  while (done_p < total || done_b < total) {
    // project block
    deadline = core::mono_ns() + period;
    for (std::size_t k = 0; k < block && done_p < total; ++k) {
      core::sleep_until_ns(deadline);
      const std::uint64_t rx0 = dev->counters().rx;
      const std::int64_t t0 = core::mono_ns();
      dev->read(m);
      core::Command c;
      c.position_mode = true;
      c.position_ref = m.position;  // hold: the same frames the bare loop sends
      dev->write(c);
      const std::int64_t t1 = core::mono_ns();
      if (k >= 20) {
        cost_p.push_back(static_cast<double>(t1 - t0) * 1e-3);
        rx_p += dev->counters().rx - rx0;
        ++done_p;
      }
      deadline += period;
      if (t1 > deadline) {
        ++overruns_p;
        deadline = t1 + period;
      }
    }
    // baseline block: drain what queued meanwhile (untimed), then the bare loop
    can_frame cf{};
    while (::read(bare, &cf, sizeof cf) == static_cast<ssize_t>(sizeof cf)) {
    }
    deadline = core::mono_ns() + period;
    for (std::size_t k = 0; k < block && done_b < total; ++k) {
      core::sleep_until_ns(deadline);
      const std::int64_t t0 = core::mono_ns();
      std::uint64_t got = 0;
      for (;;) {
        const ssize_t n = ::read(bare, &cf, sizeof cf);
        if (n != static_cast<ssize_t>(sizeof cf)) {
          if (n < 0 && errno == EINTR) continue;
          break;
        }
        ++got;
        const canid_t id = cf.can_id & CAN_SFF_MASK;
        if ((id == 0x181 || id == 0x182) && cf.len == 8) std::memcpy(&pos[(id & 0x7F) - 1], cf.data + 2, 4);
      }
      for (int j = 0; j < 2; ++j) {
        can_frame r{};
        r.can_id = 0x201u + static_cast<unsigned>(j);
        r.len = 6;
        r.data[0] = 0x0F;  // controlword: enable operation
        std::memcpy(r.data + 2, &pos[j], 4);
        while (::write(bare, &r, sizeof r) < 0 && errno == EINTR) {
        }
      }
      can_frame s{};
      s.can_id = 0x080;
      while (::write(bare, &s, sizeof s) < 0 && errno == EINTR) {
      }
      const std::int64_t t1 = core::mono_ns();
      if (k >= 20) {
        cost_b.push_back(static_cast<double>(t1 - t0) * 1e-3);
        rx_b += got;
        ++done_b;
      }
      deadline += period;
      if (t1 > deadline) {
        ++overruns_b;
        deadline = t1 + period;
      }
    }
  }
  ::close(bare);
  const bool still_enabled = dev->all_enabled();
  const std::uint64_t faults = dev->counters().faults - faults0;
  stop_drive();

  const Summary sp = summarize(cost_p, rx_p), sb = summarize(cost_b, rx_b);
  if (sb.n == 0 || rx_b == 0) {
    std::fprintf(stderr, "bench-can: the bare loop received no TPDO: no baseline\n");
    return 1;
  }
  const double r50 = sb.p50_us > 0 ? sp.p50_us / sb.p50_us : 0.0, r99 = sb.p99_us > 0 ? sp.p99_us / sb.p99_us : 0.0;
  std::printf("bench-can: %s, 2 drives (teleop-candrive), %.0f Hz, %.1f s per loop kind, alternating %d ms blocks\n",
              iface.c_str(), rate_hz, seconds, block_ms);
  std::printf("(inside an emulated VM the microseconds are TCG's, only the ratio is meaningful)\n");
  std::printf("%-26s %8s %9s %9s %9s %10s %9s\n", "loop", "cycles", "p50_us", "p99_us", "max_us", "rx/cycle", "overruns");
  std::printf("%-26s %8zu %9.2f %9.2f %9.2f %10.2f %9llu\n", "project CanDevice r+w", sp.n, sp.p50_us, sp.p99_us, sp.max_us,
              sp.rx_per_cycle, static_cast<unsigned long long>(overruns_p));
  std::printf("%-26s %8zu %9.2f %9.2f %9.2f %10.2f %9llu\n", "baseline bare read/write", sb.n, sb.p50_us, sb.p99_us,
              sb.max_us, sb.rx_per_cycle, static_cast<unsigned long long>(overruns_b));
  std::printf("%-26s %8s %9.3f %9.3f\n", "ratio project/base", "", r50, r99);
  std::printf("drives enabled at the end: %s, adapter fault events during the run: %llu\n", still_enabled ? "yes" : "NO",
              static_cast<unsigned long long>(faults));
  const auto& ev = dev->faults();
  for (std::size_t i = ev.size() >= faults ? ev.size() - faults : 0; i < ev.size(); ++i)
    std::printf("  fault at %.3f s: %s\n", ev[i].t_s, ev[i].cause.c_str());
  if (json) {
    std::printf(
        "{\"bench\":\"can\",\"project\":{\"p50_us\":%.3f,\"p99_us\":%.3f,\"max_us\":%.3f,\"cycles\":%zu,"
        "\"rx_per_cycle\":%.3f,\"overruns\":%llu,\"faults\":%llu},\"baseline\":{\"p50_us\":%.3f,\"p99_us\":%.3f,"
        "\"max_us\":%.3f,\"cycles\":%zu,\"rx_per_cycle\":%.3f,\"overruns\":%llu},\"ratio\":{\"p50\":%.4f,\"p99\":%.4f}}\n",
        sp.p50_us, sp.p99_us, sp.max_us, sp.n, sp.rx_per_cycle, static_cast<unsigned long long>(overruns_p),
        static_cast<unsigned long long>(faults), sb.p50_us, sb.p99_us, sb.max_us, sb.n, sb.rx_per_cycle,
        static_cast<unsigned long long>(overruns_b), r50, r99);
  }
  return 0;
}
