#include "uavwarp/output.hpp"

#include "uavwarp/checkpoint.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

namespace uavwarp {
namespace {

// Writes all of `data` at the fd's offset, which starts at `at`. On failure returns false with
// `done` the bytes that did reach the file and `err` the errno.
bool write_all(int fd, const char* data, std::size_t n, std::size_t& done, int& err) {
  done = 0;
  while (done < n) {
    const ssize_t w = ::write(fd, data + done, n - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      err = errno;
      return false;
    }
    if (w == 0) {
      err = EIO;
      return false;
    }
    done += static_cast<std::size_t>(w);
  }
  return true;
}

std::string temp_name(const std::string& path) {
  return path + ".tmp." + std::to_string(::getpid());
}

void sync_parent(const std::string& path) {
  // Makes the rename itself durable; a failure here loses nothing already renamed.
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  const int fd = ::open(parent.empty() ? "." : parent.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

// Writes text into the open temporary file fd, fsyncs, closes it and renames it over path.
// Closes fd and removes the temporary file whatever happens; nullopt on success.
std::optional<OutputFailure> finish_temp(int fd, const std::string& temp, const std::string& path,
                                         std::string_view text) {
  std::size_t done = 0;
  int err = 0;
  std::optional<OutputFailure> f;
  if (!write_all(fd, text.data(), text.size(), done, err))
    f = OutputFailure{path, done, err, "write at byte " + std::to_string(done)};
  else if (::fsync(fd) != 0)
    f = OutputFailure{path, text.size(), errno, "fsync"};
  if (::close(fd) != 0 && !f) f = OutputFailure{path, text.size(), errno, "close"};
  if (!f && ::rename(temp.c_str(), path.c_str()) != 0)
    f = OutputFailure{path, text.size(), errno, "rename from " + temp};
  if (f) {
    ::unlink(temp.c_str());
    return f;
  }
  sync_parent(path);
  return std::nullopt;
}

int create_temp(const std::string& temp) {
  return ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
}

}  // namespace

std::string OutputFailure::message() const {
  return file + ": " + operation + " failed: " + std::strerror(error);
}

OutputError::OutputError(OutputFailure f)
    : std::runtime_error(f.message()), failure_(std::move(f)) {}

void OutputStatus::report(OutputFailure f) noexcept {
  try {
    std::lock_guard lock(mu_);
    if (!first_) first_ = std::move(f);
  } catch (...) {
    // Out of memory for the message: the flag below still stops the run.
  }
  failed_.store(true, std::memory_order_release);
}

std::optional<OutputFailure> OutputStatus::first() const {
  std::lock_guard lock(mu_);
  return first_;
}

void OutputStatus::throw_if_failed() const {
  if (!failed()) return;
  auto f = first();
  throw OutputError(f ? std::move(*f) : OutputFailure{"output", 0, EIO, "write"});
}

// ---- OutputStream ------------------------------------------------------------------------

void OutputStream::open(const std::string& path, OutputStatus& status) {
  close();
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw OutputError(OutputFailure{path, 0, errno, "create"});
  fd_ = fd;
  path_ = path;
  status_ = &status;
  failed_ = false;
  base_ = 0;
  buf_.clear();
  buf_.reserve(kBuffer);
  ends_.clear();
  ends_.reserve(kBuffer / 16);
}

void OutputStream::reopen(const std::string& path, std::uint64_t size, OutputStatus& status) {
  close();
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT)
      throw CheckpointError(path + ": missing: the checkpoint was taken with " +
                            std::to_string(size) +
                            " bytes of it (resume into the output "
                            "directory the run wrote)");
    throw OutputError(OutputFailure{path, 0, errno, "open"});
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    throw OutputError(OutputFailure{path, 0, err, "stat"});
  }
  if (static_cast<std::uint64_t>(st.st_size) < size) {
    ::close(fd);
    throw CheckpointError(path + ": holds " + std::to_string(st.st_size) +
                          " bytes, fewer than the " + std::to_string(size) +
                          " the checkpoint recorded: it is not the file the checkpoint was taken "
                          "with");
  }
  if (::ftruncate(fd, static_cast<off_t>(size)) != 0 ||
      ::lseek(fd, static_cast<off_t>(size), SEEK_SET) < 0) {
    const int err = errno;
    ::close(fd);
    throw OutputError(OutputFailure{path, size, err, "cut back to byte " + std::to_string(size)});
  }
  fd_ = fd;
  path_ = path;
  status_ = &status;
  failed_ = false;
  base_ = size;
  buf_.clear();
  buf_.reserve(kBuffer);
  ends_.clear();
  ends_.reserve(kBuffer / 16);
}

bool OutputStream::sync() noexcept {
  if (fd_ < 0 || !flush()) return !failed_;
  if (::fdatasync(fd_) != 0) {
    fail("fdatasync", base_, errno);
    return false;
  }
  return true;
}

void OutputStream::fail(const std::string& operation, std::uint64_t offset, int error) noexcept {
  failed_ = true;
  buf_.clear();
  ends_.clear();
  try {
    status_->report(OutputFailure{path_, offset, error, operation});
  } catch (...) {
    status_->report(OutputFailure{});
  }
}

bool OutputStream::check_linked() noexcept {
  struct stat st {};
  if (::fstat(fd_, &st) != 0) {
    fail("stat", base_, errno);
    return false;
  }
  if (st.st_nlink == 0) {
    fail("write at byte " + std::to_string(base_) + " (the file was removed)", base_, ENOENT);
    return false;
  }
  return true;
}

bool OutputStream::flush() noexcept {
  if (fd_ < 0 || failed_) return !failed_;
  if (buf_.empty()) return true;
  if (!check_linked()) return false;
  std::size_t done = 0;
  int err = 0;
  if (!write_all(fd_, buf_.data(), buf_.size(), done, err)) {
    // Keep the records that reached the file whole; cut the partial one.
    std::uint64_t keep = 0;
    for (std::uint32_t e : ends_)
      if (e <= done) keep = e;
    const std::uint64_t at = base_ + done;
    base_ += keep;
    (void)::ftruncate(fd_, static_cast<off_t>(base_));
    fail("write at byte " + std::to_string(at), at, err);
    return false;
  }
  base_ += buf_.size();
  buf_.clear();
  ends_.clear();
  return true;
}

void OutputStream::record(std::span<const std::byte> bytes) noexcept {
  if (fd_ < 0 || failed_) return;
  if (buf_.size() + bytes.size() > kBuffer && !flush()) return;
  if (bytes.size() > kBuffer) {
    // Larger than the buffer: straight to the file (ends_ is empty, buf_ was just flushed).
    std::size_t done = 0;
    int err = 0;
    if (!check_linked()) return;
    if (!write_all(fd_, reinterpret_cast<const char*>(bytes.data()), bytes.size(), done, err)) {
      const std::uint64_t at = base_ + done;
      (void)::ftruncate(fd_, static_cast<off_t>(base_));
      fail("write at byte " + std::to_string(at), at, err);
      return;
    }
    base_ += bytes.size();
    return;
  }
  const auto* p = reinterpret_cast<const char*>(bytes.data());
  buf_.insert(buf_.end(), p, p + bytes.size());
  ends_.push_back(static_cast<std::uint32_t>(buf_.size()));
}

void OutputStream::printf(const char* format, ...) noexcept {
  if (fd_ < 0 || failed_) return;
  char small[512];
  va_list ap;
  va_start(ap, format);
  const int n = std::vsnprintf(small, sizeof small, format, ap);
  va_end(ap);
  if (n < 0) return;
  if (static_cast<std::size_t>(n) < sizeof small) {
    record(std::string_view(small, static_cast<std::size_t>(n)));
    return;
  }
  try {
    std::string big(static_cast<std::size_t>(n) + 1, '\0');
    va_start(ap, format);
    std::vsnprintf(big.data(), big.size(), format, ap);
    va_end(ap);
    big.pop_back();
    record(big);
  } catch (...) {
    fail("format", size(), ENOMEM);
  }
}

void OutputStream::patch(std::uint64_t offset, std::span<const std::byte> bytes) noexcept {
  if (fd_ < 0) return;
  if (!flush() && offset + bytes.size() > base_) return;
  if (offset + bytes.size() > base_) return;
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::pwrite(fd_, reinterpret_cast<const char*>(bytes.data()) + done,
                               bytes.size() - done, static_cast<off_t>(offset + done));
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      if (!failed_) fail("write at byte " + std::to_string(offset + done), offset + done, errno);
      return;
    }
    done += static_cast<std::size_t>(w);
  }
}

void OutputStream::close() noexcept {
  if (fd_ < 0) return;
  flush();
  if (!failed_) check_linked();
  if (::close(fd_) != 0 && !failed_) fail("close", base_, errno);
  fd_ = -1;
}

// ---- small result files --------------------------------------------------------------------

bool write_file_atomically(const std::string& path, std::string_view text,
                           OutputStatus& status) noexcept {
  try {
    const std::string temp = temp_name(path);
    const int fd = create_temp(temp);
    if (fd < 0) {
      status.report(OutputFailure{path, 0, errno, "create " + temp});
      return false;
    }
    if (auto f = finish_temp(fd, temp, path, text)) {
      status.report(std::move(*f));
      return false;
    }
    return true;
  } catch (...) {
    status.report(OutputFailure{path, 0, ENOMEM, "write"});
    return false;
  }
}

void remove_stale_temporaries(const std::string& dir) noexcept {
  try {
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
      const std::string name = e.path().filename().string();
      const auto at = name.rfind(".tmp.");
      if (at == std::string::npos) continue;
      char* end = nullptr;
      const long pid = std::strtol(name.c_str() + at + 5, &end, 10);
      if (pid <= 0 || *end != '\0') continue;
      if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)
        std::filesystem::remove(e.path(), ec);
    }
  } catch (...) {
    // Out of memory listing a directory: the files stay, and nothing reads them.
  }
}

void append_format(std::string& out, const char* format, ...) {
  va_list ap;
  va_start(ap, format);
  va_list again;
  va_copy(again, ap);
  char small[256];
  const int n = std::vsnprintf(small, sizeof small, format, ap);
  va_end(ap);
  if (n >= 0 && static_cast<std::size_t>(n) < sizeof small) {
    out.append(small, static_cast<std::size_t>(n));
  } else if (n >= 0) {
    const std::size_t at = out.size();
    out.resize(at + static_cast<std::size_t>(n) + 1);
    std::vsnprintf(out.data() + at, static_cast<std::size_t>(n) + 1, format, again);
    out.pop_back();
  }
  va_end(again);
}

PendingResultFile::PendingResultFile(std::string path)
    : path_(std::move(path)), temp_(temp_name(path_)) {
  // Created and removed at once: the directory takes files now, and a run that never commits
  // (or a directory that turns read-only meanwhile) leaves nothing behind.
  const int fd = create_temp(temp_);
  if (fd < 0) throw OutputError(OutputFailure{path_, 0, errno, "create"});
  ::close(fd);
  ::unlink(temp_.c_str());
}

void PendingResultFile::commit(std::string_view text) {
  const int fd = create_temp(temp_);
  if (fd < 0) throw OutputError(OutputFailure{path_, 0, errno, "create " + temp_});
  if (auto f = finish_temp(fd, temp_, path_, text)) throw OutputError(std::move(*f));
}

}  // namespace uavwarp
