#include "teleop/hw/can/transport.hpp"

namespace teleop::hw::can {

std::string_view to_string(IoStatus s) {
  switch (s) {
    case IoStatus::Ok: return "ok";
    case IoStatus::WouldBlock: return "would block";
    case IoStatus::Truncated: return "truncated read";
    case IoStatus::Down: return "interface down";
    case IoStatus::Error: return "error";
  }
  return "?";
}

struct LoopbackBus::State {
  std::vector<std::deque<Frame>*> queues;  // one per live endpoint
  std::vector<Frame> log;
  bool cut = false;
  void deliver(const Frame& f, const std::deque<Frame>* except) {
    log.push_back(f);
    for (auto* q : queues) {
      if (q != except) q->push_back(f);
    }
  }
};

namespace {
class LoopbackEndpoint : public Transport {
 public:
  explicit LoopbackEndpoint(std::shared_ptr<LoopbackBus::State> s) : s_(std::move(s)) { s_->queues.push_back(&rx_); }
  ~LoopbackEndpoint() override {
    auto& q = s_->queues;
    for (auto it = q.begin(); it != q.end(); ++it) {
      if (*it == &rx_) {
        q.erase(it);
        break;
      }
    }
  }
  LoopbackEndpoint(const LoopbackEndpoint&) = delete;
  LoopbackEndpoint& operator=(const LoopbackEndpoint&) = delete;
  IoStatus send(const Frame& f) noexcept override {
    if (!s_->cut) s_->deliver(f, &rx_);
    return IoStatus::Ok;
  }
  IoStatus receive(Frame& f) noexcept override {
    if (rx_.empty()) return IoStatus::WouldBlock;
    f = rx_.front();
    rx_.pop_front();
    return IoStatus::Ok;
  }

 private:
  std::shared_ptr<LoopbackBus::State> s_;
  std::deque<Frame> rx_;
};
}  // namespace

LoopbackBus::LoopbackBus() : s_(std::make_shared<State>()) {}
std::unique_ptr<Transport> LoopbackBus::endpoint() { return std::make_unique<LoopbackEndpoint>(s_); }
void LoopbackBus::inject(const Frame& f) { s_->deliver(f, nullptr); }
const std::vector<Frame>& LoopbackBus::log() const { return s_->log; }
void LoopbackBus::clear_log() { s_->log.clear(); }
void LoopbackBus::set_cut(bool cut) { s_->cut = cut; }

}  // namespace teleop::hw::can
