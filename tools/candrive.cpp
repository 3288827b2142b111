// teleop-candrive: simulated CANopen CiA 402 servo drives on a CAN interface, each node driving one
// joint of the SCARA arm model (identified gearmotors), so that a CAN master (teleop-slave with
// `device: {kind: can}`) runs with no hardware. Thin: flags -> hw::can::SimDriveBus + serve_drives.
#include <CLI/CLI.hpp>

#include "teleop/core/error.hpp"
#include "teleop/core/time.hpp"
#include "teleop/hw/can/drive_server.hpp"

#include <csignal>
#include <memory>
#include <cstdio>
#include <string>
#include <sys/resource.h>
#include <sys/signalfd.h>
#include <unistd.h>
#include <vector>

namespace can = teleop::hw::can;

namespace {
constexpr int kExitUsage = 2;

int usage_error(const std::string& msg) {
  std::fprintf(stderr, "teleop-candrive: %s\n", msg.c_str());
  return kExitUsage;
}

// SIGINT and SIGTERM as a descriptor serve_drives polls (blocked for the process: no handler runs).
int stop_signal_fd() {
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGTERM);
  sigprocmask(SIG_BLOCK, &mask, nullptr);
  return signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);
}

void print_start(const std::string& iface, const std::vector<can::SimDriveParams>& drives, const std::string& state_file,
                 const can::DriveStateFile* state) {
  if (state) {
    const auto before = state->load();
    std::string kept = "nothing (a new arm)";
    if (before) {
      kept = "arm at " + std::to_string(before->position_rad[0]) + ", " + std::to_string(before->position_rad[1]) + " rad, " +
             std::to_string(static_cast<double>(teleop::core::mono_ns() - before->t_ns) * 1e-9) + " s after it was saved";
    }
    std::fprintf(stderr, "teleop-candrive: state file %s: resuming from %s\n", state_file.c_str(), kept.c_str());
  }
  std::string list;
  for (const auto& d : drives) list += (list.empty() ? "" : ", ") + std::to_string(d.node) + " (joint " + std::to_string(d.joint) + ")";
  std::fprintf(stderr, "teleop-candrive: drives %s on %s\n", list.c_str(), iface.c_str());
}

void print_end(const can::ServeStats& st, bool io_error, const can::SocketCan& sock) {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const double cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                       static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
  std::fprintf(stderr, "teleop-candrive: %.1f s (cpu %.2f s), rx %llu tx %llu tx_failed %llu truncated %llu error_frames %llu%s\n",
               st.seconds, cpu_s, static_cast<unsigned long long>(st.rx), static_cast<unsigned long long>(st.tx),
               static_cast<unsigned long long>(st.tx_failed), static_cast<unsigned long long>(st.rx_truncated),
               static_cast<unsigned long long>(st.error_frames), io_error ? (" (stopped: " + sock.describe_error() + ")").c_str() : "");
}

// Opens the bus and serves the drives until SIGINT/SIGTERM or `duration_s`; the exit code.
int serve(const std::string& iface, const std::vector<can::SimDriveParams>& drives, double duration_s,
          const std::string& state_file, bool quiet) {
  try {
    can::SimDriveBus bus(drives, can::drive_arm_params());
    can::SocketCan sock(iface, can::filters_for_nodes(bus.nodes(), true));
    const int sfd = stop_signal_fd();
    std::unique_ptr<can::DriveStateFile> state;
    if (!state_file.empty()) state = std::make_unique<can::DriveStateFile>(state_file);
    can::ServeOptions opt;
    opt.duration_s = duration_s;
    opt.stop_fd = sfd;
    opt.state = state.get();
    if (!quiet) print_start(iface, drives, state_file, state.get());
    bool io_error = false;
    const can::ServeStats st = can::serve_drives(sock, bus, opt, io_error);
    if (sfd >= 0) ::close(sfd);
    if (!quiet) print_end(st, io_error, sock);
    return io_error ? 1 : 0;
  } catch (const teleop::core::ParamError& e) {
    return usage_error(e.what());
  } catch (const teleop::core::ConfigError& e) {
    const std::string what = e.what();
    return usage_error(what.rfind("--state-file", 0) == 0 ? what : "--interface: " + what);
  }
}

}  // namespace

// Long: the CLI11 option declarations, a flat list; the work is in hw::can (drive_params, serve_drives).
int main(int argc, char** argv) {
  CLI::App app{
      "teleop-candrive: simulated CiA 402 servo drives on a CAN bus (one process per bus).\n"
      "Each --node ID:JOINT is a drive answering like a real one: NMT, expedited SDO (object\n"
      "dictionary with mode of operation 0x6060, PDO mapping 0x1600/0x1A00/0x1A01, heartbeat 0x1017),\n"
      "SYNC-triggered PDOs (RPDO target position/torque + controlword, TPDO statusword, position,\n"
      "torque, velocity), the CiA 402 power state machine, heartbeats and EMCY. Behind every node is a\n"
      "joint of the SCARA arm model (the identified gearmotor) driven by the drive's position loop\n"
      "(CSP, mode 8) or current loop (CST, mode 10), in real time.\n"
      "Examples:\n"
      "  ip link add dev vcan0 type vcan && ip link set vcan0 up     # a virtual bus (root)\n"
      "  teleop-candrive --interface vcan0 --node 1:0 --node 2:1\n"
      "  teleop-candrive --interface vcan0 --node 1:0 --node 2:1 --fault-node 2 --emcy-at 3 --emcy-code 0x2310\n"
      "  candump -L vcan0                                             # watch the traffic\n"
      "Fault injection times count from the start of the process; --fault-node picks the drive\n"
      "(default: the first). Stops on SIGINT/SIGTERM or after --duration; prints its counters.\n"
      "Exit: 0 stopped normally, 1 the socket failed while running, 2 bad flags or interface."};
  std::string iface = "vcan0";
  can::DriveBusFlags f;
  double duration = 0;
  bool quiet = false;
  std::string state_file;
  app.add_option("--interface,-i", iface, "CAN interface (SocketCAN), e.g. vcan0 or can0")->capture_default_str();
  app.add_option("--node,-n", f.nodes, "a drive: NODE_ID[:JOINT], id 1..127, joint 0 or 1 (default: its position)")
      ->required();
  app.add_option("--counts-per-rad", f.counts_per_rad, "encoder counts per radian (all nodes); the master's counts_per_rad must match")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--rated-torque-Nm", f.rated_torque_Nm, "rated torque = 1000 per mille (all nodes); the master's rated_torque_Nm must match")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--kp-Nm-per-rad", f.kp_Nm_per_rad, "CSP position loop stiffness")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--kd-Nm-s-per-rad", f.kd_Nm_s_per_rad, "CSP position loop damping")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--fault-node", f.fault_node, "node the fault flags act on (default: the first --node)");
  app.add_option("--emcy-at", f.emcy_at_s, "seconds after start: send EMCY and enter the CiA 402 fault state (fault reset clears it)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--emcy-code", f.emcy_code, "EMCY error code, e.g. 0x2310 (continuous over-current), 0x3210 (over-voltage)")
      ->capture_default_str();
  app.add_option("--stop-heartbeat-at", f.stop_heartbeat_at_s, "seconds after start: stop producing heartbeats (PDOs go on)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--silent-at", f.silent_at_s, "seconds after start: the node goes silent (sends nothing, ignores the bus)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--duration", duration, "stop after this many seconds (0 = until SIGINT/SIGTERM)")->check(CLI::NonNegativeNumber);
  app.add_option("--state-file", state_file,
                 "keep the arm's position and each drive's CiA 402 state, latched error and RPDO deadline in this file and "
                 "resume from it at start: a restart (even after kill -9) is a drive cut off the bus and reconnected — "
                 "one that was running comes back in Fault (EMCY 0x8250 RPDO timeout) and needs a fault reset");
  app.add_flag("--quiet,-q", quiet, "no start and exit lines on stderr");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitUsage;
  }

  std::vector<can::SimDriveParams> drives;
  try {
    drives = can::drive_params(f);
  } catch (const teleop::core::ConfigError& e) {
    return usage_error(e.what());
  }
  return serve(iface, drives, duration, state_file, quiet);
}
