// run_link (teleop-netem link mode) on two veth pairs in a network namespace of the test's own:
//   tx0 ─veth─ lm0 [run_link] ls0 ─veth─ rx0
// Frames written on tx0 must come out of rx0 after the channel's delay, all of them without loss,
// none with 100 % loss, and both directions work; bad options throw before anything runs.
#include "teleop/emulator/link.hpp"

#include <gtest/gtest.h>

#include "temp_dir.hpp"
#include <poll.h>

#include <array>
#include <cstdint>
#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <thread>
#include <vector>

#include "netns_fixture.hpp"
#include "teleop/core/error.hpp"
#include "teleop/core/time.hpp"
#include "teleop/net/packet_socket.hpp"

using teleop::net::IoStatus;
using teleop::net::PacketSocket;

namespace {

constexpr std::uint16_t kType = 0x88B5;

std::vector<std::uint8_t> frame(std::uint32_t id) {
  std::vector<std::uint8_t> f(PacketSocket::kHeaderBytes + 14 + 64, 0);
  std::uint8_t* e = f.data() + PacketSocket::kHeaderBytes;
  std::fill_n(e, 6, 0xFF);
  e[6] = 0x02;
  e[11] = 0x07;
  e[12] = kType >> 8;
  e[13] = kType & 0xFF;
  std::memcpy(e + 14, &id, sizeof id);
  return f;
}

struct Got {
  std::vector<std::uint32_t> ids;
  std::vector<std::int64_t> t_ns;
};

// Probe frames carry ids with this bit; collect() leaves them out.
constexpr std::uint32_t kProbe = 0x80000000u;

// The id of a test frame (ethertype kType) as received by a PacketSocket; none for other frames.
std::optional<std::uint32_t> test_frame_id(std::span<const std::uint8_t> f) {
  if (teleop::net::ethertype_of(f.subspan(PacketSocket::kHeaderBytes)) != kType) return std::nullopt;
  std::uint32_t id = 0;
  std::memcpy(&id, f.data() + PacketSocket::kHeaderBytes + 14, sizeof id);
  return id;
}

// Collects test frames from `s` until `want` have come or `until_ns` passes.
Got collect(PacketSocket& s, std::int64_t until_ns, std::size_t want = SIZE_MAX) {
  Got g;
  std::vector<std::uint8_t> buf(70000);
  while (teleop::core::mono_ns() < until_ns && g.ids.size() < want) {
    pollfd p{s.fd(), POLLIN, 0};
    ::poll(&p, 1, 5);
    for (;;) {
      const auto r = s.recv(buf);
      if (r.status != IoStatus::Ok) break;
      const auto id = test_frame_id({buf.data(), r.length});
      if (!id || (*id & kProbe)) continue;
      g.ids.push_back(*id);
      g.t_ns.push_back(teleop::core::mono_ns());
    }
  }
  return g;
}

// Waits (bounded by 10 s) until the emulator forwards: probe frames from `from` until one comes
// out at `to`. The emulator's start (opening and binding its sockets) gives no other sign, and a
// frame sent before it is lost for good.
bool wait_forwarding(PacketSocket& from, PacketSocket& to) {
  const std::int64_t end = teleop::core::mono_ns() + 10'000'000'000;
  std::vector<std::uint8_t> buf(70000);
  for (std::uint32_t n = 0; teleop::core::mono_ns() < end; ++n) {
    if (from.send(frame(kProbe | n)) != IoStatus::Ok) return false;
    const std::int64_t until = teleop::core::mono_ns() + 50'000'000;
    while (teleop::core::mono_ns() < until) {
      pollfd p{to.fd(), POLLIN, 0};
      ::poll(&p, 1, 5);
      const auto r = to.recv(buf);
      if (r.status != IoStatus::Ok) continue;
      const auto id = test_frame_id({buf.data(), r.length});
      if (id && (*id & kProbe)) return true;
    }
  }
  return false;
}

teleop::emulator::LinkOptions options(const std::string& out, const std::string& m2s, const std::string& s2m,
                                  double duration_s) {
  teleop::emulator::LinkOptions o;
  o.if_master = "lm0";
  o.if_slave = "ls0";
  o.out_dir = out;
  o.m2s = teleop::net::parse_schedule({{0.0, m2s}});
  o.s2m = teleop::net::parse_schedule({{0.0, s2m}});
  o.duration_s = duration_s;
  return o;
}

// Both veth pairs of the bed: tx0 ─ lm0 (the emulator's master side), ls0 ─ rx0.
bool make_veths() {
  return teleop::test_support::make_veth("tx0", "lm0") && teleop::test_support::make_veth("ls0", "rx0");
}

struct Bed : teleop::test_support::TempDir {
  Bed() : TempDir("link") {}
  const std::string out = str();
  nlohmann::json netem_json() const {
    std::ifstream in(out + "/netem.json");
    return nlohmann::json::parse(in);
  }
};

// The test's sockets at both ends of the bed and the emulator (options `o`) in a thread of its own
// until stopped, however the test ends (an ASSERT returning early too).
struct RunningLink {
  explicit RunningLink(teleop::emulator::LinkOptions o)
      : emu([this, o = std::move(o)] { rc = teleop::emulator::run_link(o, stop); }) {}
  ~RunningLink() { (void)finish(); }
  /// Stops and joins the emulator; its return code.
  int finish() {
    stop = true;
    if (emu.joinable()) emu.join();
    return rc;
  }
  PacketSocket tx{"tx0"}, rx{"rx0"};  // opened first: a throw here leaves no thread running
  std::atomic<bool> stop{false};
  int rc = -1;
  std::thread emu;
};

}  // namespace

TEST(RunLink, RefusesTheSameInterfaceTwiceAndMissingInterfaces) {
  std::atomic<bool> stop{false};
  auto o = options("/tmp", "", "", 0.1);
  o.if_slave = o.if_master;
  EXPECT_THROW(teleop::emulator::run_link(o, stop), teleop::core::ConfigError);
  o.if_master = "nosuch-if1";
  o.if_slave = "nosuch-if2";
  EXPECT_THROW(teleop::emulator::run_link(o, stop), teleop::core::ConfigError);
  o = options("/tmp", "", "", 0.1);
  o.spin_us = 5000;
  EXPECT_THROW(teleop::emulator::run_link(o, stop), teleop::core::ParamError);
}

TEST(RunLink, ForwardsEveryFrameAfterTheDelayBothWays) {
  TELEOP_REQUIRE_PRIVATE_NETNS();
  ASSERT_TRUE(make_veths());
  Bed bed;
  // Until stopped: how long the host takes to start it must not cut the frames short.
  RunningLink link(options(bed.out, "delay 20ms", "delay 5ms", 0.0));
  PacketSocket& tx = link.tx;
  PacketSocket& rx = link.rx;
  const bool forwarding = wait_forwarding(rx, tx);  // s2m, 5 ms
  ASSERT_TRUE(forwarding) << "the emulator forwarded no probe within 10 s";
  std::vector<std::int64_t> sent;
  for (std::uint32_t i = 0; i < 50; ++i) {
    sent.push_back(teleop::core::mono_ns());
    ASSERT_EQ(tx.send(frame(i)), IoStatus::Ok);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_EQ(rx.send(frame(1000)), IoStatus::Ok);  // the other direction
  // Every frame, not most: nothing on this path may drop one. A veth pair does not; the emulator
  // holds up to max_held_frames (65536) and 50 x 92 bytes fit every socket buffer on the way
  // (the receive buffers hold about 200 KB) however late a thread runs. Collected until all are
  // in, bounded by 10 s (the frames are due 20 ms after their send).
  const Got fwd = collect(rx, teleop::core::mono_ns() + 10'000'000'000, 50);
  const Got back = collect(tx, teleop::core::mono_ns() + 10'000'000'000, 1);
  EXPECT_EQ(link.finish(), 0);
  ASSERT_EQ(fwd.ids.size(), 50u);
  for (std::size_t k = 0; k < fwd.ids.size(); ++k) {
    EXPECT_EQ(fwd.ids[k], k) << "out of order";  // constant delay never reorders
    // A lower bound only: the emulator never releases early (an upper bound would time the host).
    EXPECT_GE(fwd.t_ns[k] - sent[fwd.ids[k]], 20'000'000) << "frame " << k << " came early";
  }
  ASSERT_EQ(back.ids.size(), 1u);
  EXPECT_EQ(back.ids[0], 1000u);
  // netem.json counts what it did; the trace has one row per frame it saw.
  const auto j = bed.netem_json();
  EXPECT_EQ(j["mode"], "link");
  EXPECT_GE(j["m2s"]["released"].get<int>(), 50);
  EXPECT_EQ(j["m2s"]["dropped"].get<int>(), 0);
  EXPECT_GE(j["s2m"]["released"].get<int>(), 1);
  EXPECT_NEAR(j["m2s"]["delay_ms"]["p50"].get<double>(), 20.0, 1e-6);  // the drawn delay is exact
}

TEST(RunLink, FullLossForwardsNothingAndCountsEveryFrame) {
  TELEOP_REQUIRE_PRIVATE_NETNS();
  ASSERT_TRUE(make_veths());
  Bed bed;
  RunningLink link(options(bed.out, "loss 100%", "", 0.0));
  PacketSocket& tx = link.tx;
  PacketSocket& rx = link.rx;
  // Forwarding (probed through s2m, which has no condition) before the frames that must be lost.
  const bool forwarding = wait_forwarding(rx, tx);
  ASSERT_TRUE(forwarding) << "the emulator forwarded no probe within 10 s";
  for (std::uint32_t i = 0; i < 20; ++i) ASSERT_EQ(tx.send(frame(i)), IoStatus::Ok);
  // None may come out; 300 ms is 300x what forwarding takes here (no delay condition), the window
  // in which a wrongly forwarded frame would show.
  const Got fwd = collect(rx, teleop::core::mono_ns() + 300'000'000);
  EXPECT_EQ(link.finish(), 0);
  EXPECT_TRUE(fwd.ids.empty());
  const auto j = bed.netem_json();
  EXPECT_GE(j["m2s"]["dropped"].get<int>(), 20);
  EXPECT_EQ(j["m2s"]["released"].get<int>(), 0);
}
