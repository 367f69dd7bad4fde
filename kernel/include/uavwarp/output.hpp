// Output that leaves the simulation: every write checked where it happens, the first failure
// kept for the run to stop on, streams cut back to whole records, small files written atomically.
//
// A model writes its committed output through these (from Model::on_commit and Model::finish)
// and reports to its Model::output_status(); the kernel stops the run within one commit pass
// (one GVT round) of the first failure and run() throws OutputError.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace uavwarp {

// What failed first: the file (as the run named it), the byte offset of the write that failed,
// and the OS error.
struct OutputFailure {
  std::string file;
  std::uint64_t offset = 0;
  int error = 0;          // errno
  std::string operation;  // "write at byte 2084864", "create", "close", ...
  // "DIR/trajectory.bin: write at byte 2084864 failed: No space left on device"
  std::string message() const;
};

// An output could not be written. The CLI exits with code 1.
class OutputError : public std::runtime_error {
 public:
  explicit OutputError(OutputFailure f);
  const OutputFailure& failure() const noexcept { return failure_; }

 private:
  OutputFailure failure_;
};

// The first output failure of a run. report() may be called from any thread; failed() is a
// relaxed load, cheap enough to test once per committed event.
class OutputStatus {
 public:
  void report(OutputFailure f) noexcept;
  bool failed() const noexcept { return failed_.load(std::memory_order_relaxed); }
  std::optional<OutputFailure> first() const;
  // Throws OutputError with the first failure, if any.
  void throw_if_failed() const;

 private:
  std::atomic<bool> failed_{false};
  mutable std::mutex mu_;  // taken on failure and when reading it, never per write
  std::optional<OutputFailure> first_;
};

// A file that grows by whole records (CSV rows, trajectory frames) and is written only for
// committed events. Writes are buffered; a failed write reports to the status, cuts the file
// back to the end of the last record written whole, and turns every later call into a no-op.
// A file whose name vanished from its directory (the directory was removed) is a failure too:
// its data could never be read.
class OutputStream {
 public:
  OutputStream() = default;
  OutputStream(const OutputStream&) = delete;
  OutputStream& operator=(const OutputStream&) = delete;
  ~OutputStream() { close(); }

  // Creates or truncates `path`. Throws OutputError when it cannot (before the run, so nothing
  // is lost): the status is only for failures once the run is going.
  void open(const std::string& path, OutputStatus& status);
  // Resuming from a checkpoint: opens the existing `path`, cuts it back to `size` bytes (the
  // records after them were written past the checkpoint) and appends from there. Throws
  // CheckpointError (uavwarp/checkpoint.hpp) when the file is missing or holds fewer bytes: it is
  // not the one the checkpoint was taken with; OutputError when it cannot be opened for writing.
  void reopen(const std::string& path, std::uint64_t size, OutputStatus& status);
  bool is_open() const noexcept { return fd_ >= 0; }
  bool failed() const noexcept { return failed_; }
  const std::string& path() const noexcept { return path_; }

  // Appends one whole record.
  void record(std::span<const std::byte> bytes) noexcept;
  void record(std::string_view text) noexcept {
    record(std::as_bytes(std::span(text.data(), text.size())));
  }
  // One record, formatted.
  void printf(const char* format, ...) noexcept __attribute__((format(printf, 2, 3)));

  // Bytes of whole records the file holds or will hold once flushed.
  std::uint64_t size() const noexcept { return base_ + buf_.size(); }
  // Overwrites bytes already written (a header's count). Flushes first; ignored after a failure
  // that cut the file below offset + bytes.
  void patch(std::uint64_t offset, std::span<const std::byte> bytes) noexcept;
  // Writes what is buffered; true if the file is good.
  bool flush() noexcept;
  // Flushes and makes the data durable (fdatasync): at a checkpoint, so that the file holds at
  // least the size the checkpoint records, whatever happens to the process or the machine.
  bool sync() noexcept;
  // Flushes and closes (reporting a failed close); cut back to whole records on failure.
  void close() noexcept;

 private:
  void fail(const std::string& operation, std::uint64_t offset, int error) noexcept;
  bool check_linked() noexcept;

  int fd_ = -1;
  std::string path_;
  OutputStatus* status_ = nullptr;
  bool failed_ = false;
  std::uint64_t base_ = 0;           // bytes on disk, all whole records
  std::vector<char> buf_;            // whole records not yet written
  std::vector<std::uint32_t> ends_;  // end of each record in buf_
  static constexpr std::size_t kBuffer = 1 << 16;
};

// Writes a small result file atomically: a temporary file beside it, fsync, rename. On failure
// the temporary file is removed, `path` is left as it was, the failure reported and false
// returned.
bool write_file_atomically(const std::string& path, std::string_view text,
                           OutputStatus& status) noexcept;

// A process killed while it wrote a file atomically leaves the temporary (NAME.tmp.PID); the
// next one into the directory (a resumed run, a sweep continued) removes those whose process is
// gone. A process still running keeps its own.
void remove_stale_temporaries(const std::string& dir) noexcept;

// printf onto the end of a string: small result files are built whole, then written atomically.
void append_format(std::string& out, const char* format, ...) __attribute__((format(printf, 2, 3)));

// A small result file that must be writable, checked before the run and written at its end: a
// temporary file is created and removed at once (so a bad path fails before hours of
// simulation), and commit() writes it atomically. Uncommitted, it leaves nothing.
class PendingResultFile {
 public:
  explicit PendingResultFile(std::string path);  // throws OutputError
  const std::string& path() const noexcept { return path_; }
  // Writes, fsyncs and renames; throws OutputError. A second commit replaces the first (a
  // failure after the statistics were written turns them into the failure's).
  void commit(std::string_view text);

 private:
  std::string path_, temp_;
};

}  // namespace uavwarp
