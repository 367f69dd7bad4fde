// Byte sinks and sources for saving actor state: plain memcpy for trivially copyable states, a
// std::stream view of the same buffer for Cereal archives.
#pragma once

#include <cstddef>
#include <cstring>
#include <istream>
#include <ostream>
#include <streambuf>
#include <vector>

namespace uavwarp {

class StateWriter {
 public:
  explicit StateWriter(std::vector<std::byte>& out) : buf_(out), os_(&buf_) {}
  StateWriter(const StateWriter&) = delete;
  StateWriter& operator=(const StateWriter&) = delete;

  void write(const void* p, std::size_t n) {
    if (n == 0) return;  // p may be null (an empty container's data())
    auto& v = buf_.out;
    const std::size_t at = v.size();
    v.resize(at + n);
    std::memcpy(v.data() + at, p, n);
  }
  std::ostream& stream() { return os_; }

 private:
  struct Buf : std::streambuf {
    explicit Buf(std::vector<std::byte>& o) : out(o) {}
    std::streamsize xsputn(const char* s, std::streamsize n) override {
      if (n <= 0) return 0;  // s may be null (an empty vector's data())
      const std::size_t at = out.size();
      out.resize(at + static_cast<std::size_t>(n));
      std::memcpy(out.data() + at, s, static_cast<std::size_t>(n));
      return n;
    }
    int_type overflow(int_type c) override {
      if (c != traits_type::eof()) out.push_back(static_cast<std::byte>(c));
      return c;
    }
    std::vector<std::byte>& out;
  };
  Buf buf_;
  std::ostream os_;
};

class StateReader {
 public:
  StateReader() : is_(&buf_) {}
  StateReader(const StateReader&) = delete;
  StateReader& operator=(const StateReader&) = delete;

  void reset(const std::byte* p, std::size_t n) {
    buf_.reset(p, n);
    is_.clear();
  }
  void read(void* p, std::size_t n) {
    if (n == 0) return;
    std::memcpy(p, buf_.cur(), n);
    buf_.skip(n);
  }
  std::istream& stream() { return is_; }
  std::size_t consumed() const { return buf_.consumed(); }

 private:
  struct Buf : std::streambuf {
    void reset(const std::byte* p, std::size_t n) {
      auto* c = const_cast<char*>(reinterpret_cast<const char*>(p));
      begin = c;
      setg(c, c, c + n);
    }
    const char* cur() const { return gptr(); }
    void skip(std::size_t n) { gbump(static_cast<int>(n)); }
    std::size_t consumed() const { return static_cast<std::size_t>(gptr() - begin); }
    char* begin = nullptr;
  };
  Buf buf_;
  std::istream is_;
};

}  // namespace uavwarp
