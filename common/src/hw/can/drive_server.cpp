#include "teleop/hw/can/drive_server.hpp"

#include "teleop/core/time.hpp"

#include <cerrno>
#include <poll.h>

namespace teleop::hw::can {

ServeStats serve_drives(SocketCan& socket, SimDriveBus& drives, const ServeOptions& opt, bool& io_error) {
  ServeStats st;
  io_error = false;
  std::vector<Frame> out;
  out.reserve(64);
  const std::int64_t t0 = core::mono_ns();
  const std::int64_t end = opt.duration_s > 0 ? t0 + core::s_to_ns(opt.duration_s) : INT64_MAX;
  auto flush = [&] {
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
  };
  drives.power_on(t0, out);
  flush();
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
      flush();  // answer SDOs and SYNCs at once
    }
    drives.poll(core::mono_ns(), out);
    flush();
  }
  st.seconds = core::ns_to_s(core::mono_ns() - t0);
  return st;
}

}  // namespace teleop::hw::can
