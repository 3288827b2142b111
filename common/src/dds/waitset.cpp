#include "teleop/dds/waitset.hpp"

#include <array>

namespace teleop::dds {

WaitSet::WaitSet(const Participant& pp)
    : ws_(check_entity(dds_create_waitset(pp.handle()), "dds_create_waitset")),
      guard_(check_entity(dds_create_guardcondition(pp.handle()), "dds_create_guardcondition")) {
  check_ret(dds_waitset_attach(ws_.get(), guard_.get(), kWakeToken), "dds_waitset_attach(guard)");
}

void WaitSet::attach_reader(dds_entity_t reader, std::intptr_t token) {
  Entity rc(check_entity(dds_create_readcondition(reader, DDS_ANY_STATE), "dds_create_readcondition"));
  check_ret(dds_waitset_attach(ws_.get(), rc.get(), token), "dds_waitset_attach(reader)");
  conditions_.push_back(std::move(rc));
}

std::size_t WaitSet::wait(std::chrono::nanoseconds timeout, std::span<std::intptr_t> triggered) noexcept {
  std::array<dds_attach_t, 32> xs{};
  const dds_return_t n =
      dds_waitset_wait(ws_.get(), xs.data(), xs.size(), static_cast<dds_duration_t>(timeout.count()));
  if (n <= 0) return 0;
  const auto ready = static_cast<std::size_t>(n);
  bool woken = false;
  for (std::size_t i = 0; i < ready && i < xs.size(); ++i) {
    if (xs[i] == kWakeToken) woken = true;
    if (i < triggered.size()) triggered[i] = xs[i];
  }
  if (woken) {
    bool was = false;
    (void)dds_take_guardcondition(guard_.get(), &was);  // re-arm
  }
  return ready;
}

void WaitSet::wake() noexcept { (void)dds_set_guardcondition(guard_.get(), true); }

}  // namespace teleop::dds
