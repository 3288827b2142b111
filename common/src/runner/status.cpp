#include "teleop/runner/status.hpp"

#include <algorithm>
#include <cmath>

#include "teleop/core/stats.hpp"
#include "teleop/safety/types.hpp"

namespace teleop::runner {

namespace {
constexpr std::size_t kRttWindow = 500;  // rows: 0.5 s at 1 kHz

const char* state_name(int s) {
  if (s < 0 || s >= static_cast<int>(safety::kNodeStateCount)) return "starting";
  return safety::to_string(static_cast<safety::NodeState>(s));
}
}  // namespace

StatusLine::StatusLine(const std::string& run_dir, double duration_s, bool tty, std::FILE* out, double plain_period_s)
    : mt_(run_dir + "/master.csv"), st_(run_dir + "/slave.csv"), duration_s_(duration_s), tty_(tty), out_(out),
      period_s_(plain_period_s) {}

void StatusLine::absorb(metrics::CsvTail& tail, NodeStatus& st) {
  std::vector<std::vector<double>> rows;
  if (!tail.poll(rows) || rows.empty()) return;
  add_rows(st, rows, {tail.col("t_s"), tail.col("state"), tail.col("rtt_ms"), tail.col("r_seq")});
}

void StatusLine::add_rows(bool master, const std::vector<std::vector<double>>& rows, const RowColumns& c) {
  add_rows(master ? m_ : s_, rows, c);
}

void StatusLine::add_rows(NodeStatus& st, const std::vector<std::vector<double>>& rows, const RowColumns& c) {
  const int ct = c.t_s, cs = c.state, cr = c.rtt_ms, cq = c.r_seq;
  for (const auto& r : rows) {
    if (ct >= 0) st.t_s = r[ct];
    if (cs >= 0) {
      const int s = static_cast<int>(r[cs]);
      if (s != st.state && st.state >= 0 &&
          (s == static_cast<int>(safety::NodeState::Safe) || s == static_cast<int>(safety::NodeState::Fault))) {
        ++st.faults;
      }
      st.state = s;
    }
    if (cr >= 0 && std::isfinite(r[cr])) {
      st.rtt_ms.push_back(r[cr]);
      if (st.rtt_ms.size() > 2 * kRttWindow) st.rtt_ms.erase(st.rtt_ms.begin(), st.rtt_ms.end() - kRttWindow);
    }
    if (cq >= 0 && std::isfinite(r[cq]) && r[cq] > 0) {
      if (st.seq_first < 0) st.seq_first = r[cq];
      if (r[cq] > st.seq_last) {
        st.seq_last = r[cq];
        ++st.seq_seen;
      }
    }
  }
}

std::string StatusLine::text() const {
  auto gaps = [](const NodeStatus& n) {
    if (n.seq_first < 0 || n.seq_last < n.seq_first) return std::string("n/a");
    const double span = n.seq_last - n.seq_first + 1;
    char b[32];
    std::snprintf(b, sizeof b, "%.1f%%", 100.0 * std::clamp(1.0 - static_cast<double>(n.seq_seen) / span, 0.0, 1.0));
    return std::string(b);
  };
  std::string rtt = "n/a";
  if (!m_.rtt_ms.empty()) {
    const std::size_t k = std::min(kRttWindow, m_.rtt_ms.size());
    const std::vector<double> last(m_.rtt_ms.end() - static_cast<std::ptrdiff_t>(k), m_.rtt_ms.end());
    char b[32];
    std::snprintf(b, sizeof b, "%.3g ms", core::percentile(last, 0.5));
    rtt = b;
  }
  char t[48];
  if (duration_s_ > 0) std::snprintf(t, sizeof t, "%5.1f/%g", std::max(m_.t_s, s_.t_s), duration_s_);
  else std::snprintf(t, sizeof t, "%5.1f", std::max(m_.t_s, s_.t_s));  // the DDS view without a config
  char line[256];
  std::snprintf(line, sizeof line, "t %s s | master %-8s | slave %-8s | rtt p50 %s | seq gaps m2s %s s2m %s | faults %llu",
                t, state_name(m_.state), state_name(s_.state), rtt.c_str(),
                gaps(s_).c_str(), gaps(m_).c_str(), static_cast<unsigned long long>(m_.faults + s_.faults));
  return line;
}

void StatusLine::update(double elapsed_s) {
  const double period = tty_ ? 0.25 : period_s_;
  if (elapsed_s - last_print_s_ < period) return;
  last_print_s_ = elapsed_s;
  poll();
  if (m_.state < 0 && s_.state < 0) return;  // nodes still waiting for each other
  if (tty_) {
    std::fprintf(out_, "\r\033[K%s", text().c_str());
  } else {
    std::fprintf(out_, "[status] %s\n", text().c_str());
  }
  std::fflush(out_);
  printed_ = true;
}

void StatusLine::poll() {
  absorb(mt_, m_);
  absorb(st_, s_);
}

void StatusLine::finish() {
  if (tty_ && printed_) {
    std::fputc('\n', out_);
    std::fflush(out_);
  }
}

std::string hms(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--";
  char b[32];
  const int t = static_cast<int>(s + 0.5);
  if (t >= 3600) std::snprintf(b, sizeof b, "%d:%02d:%02d", t / 3600, (t / 60) % 60, t % 60);
  else std::snprintf(b, sizeof b, "%02d:%02d", t / 60, t % 60);
  return b;
}

SweepStatus::SweepStatus(std::size_t planned, std::size_t already, std::size_t to_run, bool tty, std::FILE* out,
                         double plain_period_s)
    : planned_(planned), already_(already), to_run_(to_run), tty_(tty), out_(out), period_s_(plain_period_s) {}

std::string SweepStatus::text(double elapsed_s, const SweepCounts& c) const {
  const std::size_t finished = already_ + c.done;
  const double eta = c.done > 0 ? elapsed_s / static_cast<double>(c.done) * static_cast<double>(to_run_ - std::min(c.done, to_run_))
                                : NAN;
  char line[200];
  std::snprintf(line, sizeof line, "[%zu/%zu] %3.0f%%  running %zu  failed %zu  elapsed %s  ETA %s", finished, planned_,
                planned_ ? 100.0 * static_cast<double>(finished) / static_cast<double>(planned_) : 100.0, c.running,
                c.failed, hms(elapsed_s).c_str(), c.done < to_run_ ? hms(eta).c_str() : "00:00");
  return line;
}

void SweepStatus::update(double elapsed_s, const SweepCounts& c, bool force) {
  const double period = tty_ ? 0.25 : period_s_;
  if (!force && elapsed_s - last_print_s_ < period) return;
  last_print_s_ = elapsed_s;
  if (tty_) {
    std::fprintf(out_, "\r\033[K%s", text(elapsed_s, c).c_str());
  } else {
    std::fprintf(out_, "[sweep] %s\n", text(elapsed_s, c).c_str());
  }
  std::fflush(out_);
  printed_ = true;
}

void SweepStatus::finish() {
  if (tty_ && printed_) {
    std::fputc('\n', out_);
    std::fflush(out_);
  }
}

}  // namespace teleop::runner
