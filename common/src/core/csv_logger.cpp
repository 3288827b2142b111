#include "teleop/core/csv_logger.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>

#include "teleop/core/error.hpp"

namespace teleop::core {

namespace {
// Longest shortest-round-trip double: "-2.2250738585072014e-308" (24 chars) plus the separator.
constexpr std::size_t kMaxFieldChars = 25;
constexpr std::size_t kMinBufferBytes = 64 * 1024;

std::size_t checked_capacity(std::size_t c) {
  if (c == 0) throw ParamError("capacity_rows", "must be >= 1");
  return c;
}
std::size_t checked_width(const std::vector<std::string>& cols) {
  if (cols.empty()) throw ParamError("columns", "a CSV log needs at least one column");
  for (const auto& c : cols) {
    if (c.empty() || c.find_first_of(",\"\r\n") != std::string::npos) {
      throw ParamError("columns", "column name '" + c + "' must be non-empty and contain no comma, quote or newline");
    }
  }
  return cols.size();
}
}  // namespace

CsvLogger::CsvLogger(std::string path, std::vector<std::string> columns, std::size_t capacity_rows, int flush_ms)
    : path_(std::move(path)),
      columns_(std::move(columns)),
      flush_ms_(flush_ms),
      ring_(checked_capacity(capacity_rows), checked_width(columns_)) {
  if (flush_ms < 1) throw ParamError("flush_ms", "value " + std::to_string(flush_ms) + " must be >= 1");
  max_line_ = columns_.size() * kMaxFieldChars + 1;
  buf_.resize(std::max(kMinBufferBytes, 4 * max_line_));

  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    const int err = errno;
    throw ConfigError("cannot open CSV log '" + path_ + "': " + std::strerror(err));
  }
  std::string header;
  for (std::size_t i = 0; i < columns_.size(); ++i) {
    if (i) header += ',';
    header += columns_[i];
  }
  header += '\n';
  if (!write_all(header.data(), header.size())) {
    const int err = write_error_.load();
    ::close(fd_);
    fd_ = -1;
    throw ConfigError("cannot write CSV log '" + path_ + "': " + std::strerror(err));
  }
  writer_ = std::thread([this] { writer_main(); });
}

CsvLogger::~CsvLogger() { close(); }

bool CsvLogger::log(std::span<const double> row) noexcept {
  // Single producer, so a load+store increment is enough (no locked instruction in the loop).
  if (closed_.load(std::memory_order_relaxed) || !ring_.try_push(row)) {
    dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    return false;
  }
  return true;
}

void CsvLogger::close() {
  if (closed_.exchange(true)) return;
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  if (writer_.joinable()) writer_.join();
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

void CsvLogger::writer_main() {
  // Waking every flush_ms / 2 bounds a row's time in memory to about flush_ms.
  const auto period = std::chrono::milliseconds(std::max(1, flush_ms_ / 2));
  std::unique_lock<std::mutex> lk(mu_);
  while (!stop_) {
    lk.unlock();
    drain_once();
    flush_buffer();
    lk.lock();
    cv_.wait_for(lk, period, [this] { return stop_; });
  }
  lk.unlock();
  // close(): everything logged before closed_ was set is in the ring now.
  drain_once();
  flush_buffer();
}

bool CsvLogger::drain_once() {
  bool any = false;
  for (;;) {
    const std::span<const double> row = ring_.front();
    if (row.empty()) break;
    if (used_ + max_line_ > buf_.size()) flush_buffer();
    char* p = buf_.data() + used_;
    char* const end = buf_.data() + buf_.size();
    for (std::size_t i = 0; i < row.size(); ++i) {
      if (i) *p++ = ',';
      // Shortest representation that parses back to the same double; never fails given max_line_.
      p = std::to_chars(p, end, row[i]).ptr;
    }
    *p++ = '\n';
    used_ = static_cast<std::size_t>(p - buf_.data());
    ++buffered_rows_;
    ring_.pop();
    any = true;
  }
  return any;
}

void CsvLogger::flush_buffer() {
  if (used_ == 0) return;
  if (write_error_.load(std::memory_order_relaxed) == 0 && write_all(buf_.data(), used_)) {
    written_.fetch_add(buffered_rows_, std::memory_order_relaxed);
  } else {
    // After a failed write the file may end mid-line; stop writing rather than corrupt it further.
    unwritten_.fetch_add(buffered_rows_, std::memory_order_relaxed);
  }
  used_ = 0;
  buffered_rows_ = 0;
}

bool CsvLogger::write_all(const char* p, std::size_t n) noexcept {
  while (n > 0) {
    const ssize_t k = ::write(fd_, p, n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) {  // k == 0 cannot happen for a regular file; treat it as "no space" rather than spin
      int expected = 0;
      write_error_.compare_exchange_strong(expected, k < 0 ? errno : ENOSPC);
      return false;
    }
    p += k;
    n -= static_cast<std::size_t>(k);
  }
  return true;
}

}  // namespace teleop::core
