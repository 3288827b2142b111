#pragma once
// Per-cycle CSV log written from a real-time loop (docs/architecture.md "per-node CSV, one row per cycle").
//
// log() only copies the row into a preallocated SPSC ring: no allocation, no lock, no system call,
// so it is safe inside a SCHED_FIFO loop. A writer thread wakes every flush_ms / 2, drains the ring,
// formats whole lines (shortest round-trip decimal via std::to_chars, so parsing a value back with
// strtod gives the identical double; nan / inf / -inf spelled that way) and hands them to the kernel
// with write(2) (partial writes and EINTR retried). Data is "in the kernel", not fsync'ed: a SIGKILL
// of the process loses at most the rows logged in the last flush_ms; a power cut may lose more.
//
// Whole lines only: a line is formatted completely into the buffer before any of it is written, and
// each write(2) ends at a line end. (Caveat, from Linux's generic_perform_write: a regular-file write
// that is in progress when SIGKILL arrives can stop at a page-cache page boundary; one write per
// flush keeps that window to microseconds, but a reader should still ignore an unterminated last line.)
//
// When the ring is full (the writer is starved or the disk is slow), log() drops the row and counts
// it: the loop never waits for the disk.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <initializer_list>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "teleop/core/ring_buffer.hpp"

namespace teleop::core {

class CsvLogger {
 public:
  /// Opens (truncates) `path`, writes the header line `columns` joined by ',' and starts the
  /// writer thread. Throws ConfigError naming the path and strerror when the file cannot be opened
  /// or the header cannot be written; ParamError("columns") when empty, ("capacity_rows") when 0,
  /// ("flush_ms") unless >= 1.
  CsvLogger(std::string path, std::vector<std::string> columns, std::size_t capacity_rows = 1 << 16,
            int flush_ms = 100);
  ~CsvLogger();
  CsvLogger(const CsvLogger&) = delete;
  CsvLogger& operator=(const CsvLogger&) = delete;

  /// Single producer: call from one thread at a time (the loop). Copies the row; false (and one
  /// drop counted) when row.size() != columns().size(), when the ring is full, or after close().
  bool log(std::span<const double> row) noexcept;
  bool log(std::initializer_list<double> row) noexcept { return log(std::span<const double>(row.begin(), row.size())); }

  /// Drains every row already logged, writes it, joins the writer and closes the file. Idempotent.
  void close();

  /// Rows lost: refused by log() plus rows a failed write(2) could not store.
  std::uint64_t dropped() const noexcept {
    return dropped_.load(std::memory_order_relaxed) + unwritten_.load(std::memory_order_relaxed);
  }
  /// Rows handed to the kernel (header not counted).
  std::uint64_t written() const noexcept { return written_.load(std::memory_order_relaxed); }
  /// errno of the first failed write(2), 0 if none. Writing stops after it.
  int write_error() const noexcept { return write_error_.load(std::memory_order_relaxed); }

  const std::string& path() const noexcept { return path_; }
  const std::vector<std::string>& columns() const noexcept { return columns_; }

 private:
  void writer_main();
  bool drain_once();     // formats and writes everything in the ring; true if anything was popped
  void flush_buffer();   // writes buf_[0, used_) (whole lines) with write(2)
  bool write_all(const char* p, std::size_t n) noexcept;

  std::string path_;
  std::vector<std::string> columns_;
  int flush_ms_;
  int fd_ = -1;
  SpscRowRing<double> ring_;
  std::vector<char> buf_;          // formatted whole lines awaiting write(2)
  std::size_t used_ = 0;
  std::size_t buffered_rows_ = 0;  // rows in buf_
  std::size_t max_line_ = 0;       // upper bound of one formatted line

  std::atomic<std::uint64_t> dropped_{0};    // written only by the producer (log())
  std::atomic<std::uint64_t> unwritten_{0};  // written only by the writer thread
  std::atomic<std::uint64_t> written_{0};
  std::atomic<int> write_error_{0};
  std::atomic<bool> closed_{false};

  std::mutex mu_;                  // only for the writer's sleep / close() wake-up, never in log()
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread writer_;
};

}  // namespace teleop::core
