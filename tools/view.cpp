// The viewer's server: static assets from tools/viewer/, the run's files under /run/ (with HTTP
// Range, so the page can seek in a trajectory too big to load whole), and /api/run with the
// result of checking every file, so a broken run directory is explained, not a blank page.
#include "view.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <httplib.h>
#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string_view>
#include <thread>

#include "command_line.hpp"

#ifndef UAVWARP_VIEWER_DIR
#define UAVWARP_VIEWER_DIR ""
#endif

namespace uavwarp::view {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using uwcli::UsageError;

// ---- file checks -------------------------------------------------------------------------

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Splits one CSV line on commas outside double quotes.
std::size_t csv_fields(std::string_view line) {
  std::size_t n = 1;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (c == ',' && !quoted) ++n;
  }
  return n;
}

std::vector<std::string> split_header(std::string_view line) {
  std::vector<std::string> out(1);
  for (char c : line) {
    if (c == ',')
      out.emplace_back();
    else if (c != '\r')
      out.back() += c;
  }
  return out;
}

// A CSV is well formed when its header has the columns the page reads and every row has as many
// fields as the header.
std::string check_csv(const fs::path& p, const std::vector<std::string_view>& columns) {
  std::ifstream in(p, std::ios::binary);
  std::string line;
  if (!std::getline(in, line) || line.empty()) return "empty file (no header line)";
  const auto header = split_header(line);
  for (auto c : columns) {
    bool found = false;
    for (const auto& h : header) found = found || h == c;
    if (!found) return "header has no column '" + std::string(c) + "'";
  }
  for (std::size_t row = 2; std::getline(in, line); ++row) {
    if (line.empty()) continue;
    const std::size_t n = csv_fields(line);
    if (n != header.size())
      return "line " + std::to_string(row) + " has " + std::to_string(n) + " fields, the header " +
             std::to_string(header.size());
  }
  return {};
}

std::string check_json(const fs::path& p, const std::vector<std::string_view>& keys) {
  json j;
  try {
    j = json::parse(read_all(p));
  } catch (const json::parse_error& e) {
    return std::string("not valid JSON: ") + e.what();
  }
  if (!j.is_object()) return "not a JSON object";
  for (auto k : keys)
    if (!j.contains(std::string(k))) return "has no key '" + std::string(k) + "'";
  return {};
}

template <class T>
T load_le(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);  // the format is little-endian, as is every host we build for
  return v;
}

// The header's own promises (model/uav/README.md): magic, version, frame size from the counts,
// and a file exactly as long as header + frames.
std::string check_trajectory(const fs::path& p, std::uintmax_t size) {
  std::array<unsigned char, 64> h{};
  std::ifstream in(p, std::ios::binary);
  if (size < h.size() || !in.read(reinterpret_cast<char*>(h.data()), h.size()))
    return "shorter than its 64-byte header";
  if (std::memcmp(h.data(), "UAVTRJ1\0", 8) != 0) return "no UAVTRJ1 magic at the start";
  const auto version = load_le<std::uint32_t>(&h[8]);
  if (version != 1) return "version " + std::to_string(version) + ", this viewer reads 1";
  const auto header_bytes = load_le<std::uint32_t>(&h[12]);
  const std::uint64_t u = load_le<std::uint32_t>(&h[16]), t = load_le<std::uint32_t>(&h[20]),
                      o = load_le<std::uint32_t>(&h[24]);
  const auto frame_bytes = load_le<std::uint32_t>(&h[28]);
  const auto frames = load_le<std::uint64_t>(&h[48]);
  if (header_bytes != 64 + 12 * o + 8 * t + 12 * u)
    return "header_bytes " + std::to_string(header_bytes) + " does not match its counts";
  if (frame_bytes != 8 + 28 * u + 16 * t + 16 * o)
    return "frame_bytes " + std::to_string(frame_bytes) + " does not match its counts";
  const std::uintmax_t expected = header_bytes + frames * frame_bytes;
  if (size != expected)
    return "truncated or padded: " + std::to_string(frames) + " frames need " +
           std::to_string(expected) + " bytes, the file has " + std::to_string(size);
  if (frames == 0) return "no frames";
  return {};
}

// Why a file the viewer reads is there but cannot be read, or "" (readable, or simply missing).
// Something other than a file in its place is named before the open, which would succeed on a
// directory and block on a FIFO; the open then tells a permission or other OS error.
std::string unreadable(const fs::path& p) {
  std::error_code ec;
  const auto link = fs::symlink_status(p, ec);
  if (ec || !fs::exists(link)) return {};
  const auto target = fs::status(p, ec);
  if (fs::is_symlink(link) && !fs::exists(target))
    return "a symbolic link to " + fs::read_symlink(p, ec).string() + ", which does not exist";
  if (fs::is_directory(target)) return "a directory, not a file";
  if (!fs::is_regular_file(target)) return "not a regular file";
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return std::string("cannot open: ") + std::strerror(errno);
  ::close(fd);
  return {};
}

// ---- serving -----------------------------------------------------------------------------

std::string_view mime_type(const fs::path& p) {
  static const std::map<std::string, std::string_view> types = {
      {".html", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".csv", "text/csv; charset=utf-8"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".bin", "application/octet-stream"}};
  const auto it = types.find(p.extension().string());
  return it == types.end() ? "application/octet-stream" : it->second;
}

struct Fd {
  int fd;
  explicit Fd(int f) : fd(f) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() { ::close(fd); }
};

// An answer the page can show as it is: the status and a line of text saying why.
void fail(httplib::Response& res, int status, const std::string& message) {
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  res.set_content(message + "\n", "text/plain; charset=utf-8");
}

std::string os_error(const char* what, const fs::path& p, int err) {
  return std::string(what) + " " + p.string() + ": " + std::strerror(err);
}

// Streams a file through httplib's content provider, so the page can read one frame of a large
// trajectory by a Range request without the whole file being read.
//
// httplib 0.11 applies a Range header itself after the handler, without checking it against the
// content length: a range past the end would be promised in Content-Length, then cut off when the
// file runs out, and the page would see a broken connection instead of a reason (and an error
// body would be cut to the range too). So the range is answered here, against the size of the
// file at this request, and the request's ranges are cleared so that httplib sends what is set.
// The Request is a non-const local of httplib's process_request, so the cast is well defined.
void serve_file(const fs::path& p, const httplib::Request& req, httplib::Response& res) {
  auto& req_ranges = const_cast<httplib::Request&>(req).ranges;
  const httplib::Ranges ranges = std::move(req_ranges);
  req_ranges.clear();

  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    return fail(res,
                err == ENOENT || err == ENOTDIR ? 404
                : err == EACCES || err == EPERM ? 403
                                                : 500,
                os_error("cannot open", p, err));
  }
  // The provider may run after this handler returns, so it owns the fd.
  auto file = std::make_shared<Fd>(fd);
  struct stat st {};
  if (::fstat(fd, &st) != 0) return fail(res, 500, os_error("cannot stat", p, errno));
  // A directory opens fine and only fails at the first read, after the headers went out.
  if (!S_ISREG(st.st_mode))
    return fail(
        res, 500,
        p.string() + ": not a regular file" + (S_ISDIR(st.st_mode) ? " (a directory)" : ""));
  const auto size = static_cast<std::size_t>(st.st_size);

  std::size_t first = 0, length = size;
  // Several ranges: RFC 9110 lets a server send the whole file instead, and the page asks for one.
  if (ranges.size() == 1 && !(ranges[0].first < 0 && ranges[0].second < 0)) {
    const auto [a, b] = ranges[0];  // -1: that end was left out ("bytes=-N", "bytes=N-")
    const std::string asked =
        "bytes=" + (a < 0 ? "" : std::to_string(a)) + "-" + (b < 0 ? "" : std::to_string(b));
    std::size_t last = 0;
    bool satisfiable = size > 0;
    if (a < 0) {  // the last b bytes
      satisfiable = satisfiable && b > 0;
      first = static_cast<std::size_t>(b) < size ? size - static_cast<std::size_t>(b) : 0;
      last = size - 1;
    } else {
      satisfiable = satisfiable && static_cast<std::size_t>(a) < size && (b < 0 || b >= a);
      first = static_cast<std::size_t>(a);
      last = b < 0 ? size - 1 : std::min(static_cast<std::size_t>(b), size - 1);
    }
    if (!satisfiable) {
      res.set_header("Content-Range", "bytes */" + std::to_string(size));
      return fail(res, 416,
                  "range " + asked + " is past the end of " + p.string() + ", which has " +
                      std::to_string(size) +
                      " bytes now (shorter than when the page read its size: truncated while "
                      "being served?)");
    }
    length = last - first + 1;
    res.status = 206;
    res.set_header("Content-Range", "bytes " + std::to_string(first) + "-" + std::to_string(last) +
                                        "/" + std::to_string(size));
  }
  res.set_header("Accept-Ranges", "bytes");
  res.set_header("Cache-Control", "no-store");
  if (length == 0) {
    res.set_content(std::string(), std::string(mime_type(p)));
    return;
  }
  res.set_content_provider(
      length, std::string(mime_type(p)),
      [file, first, path = p.string()](std::size_t offset, std::size_t length,
                                       httplib::DataSink& sink) {
        std::array<char, 1 << 16> buf;
        while (length > 0) {
          const auto n = ::pread(file->fd, buf.data(), std::min(length, buf.size()),
                                 static_cast<off_t>(first + offset));
          if (n < 0 && errno == EINTR) continue;
          if (n <= 0) {
            // It shrank (or failed) after its length went out in Content-Length: all that is
            // left is to close the connection, which the page reports as a failed read of it.
            std::fprintf(stderr,
                         "uavwarp view: %s: %s at byte %zu while serving it; connection closed\n",
                         path.c_str(), n == 0 ? "ended early (truncated)" : std::strerror(errno),
                         first + offset);
            return false;
          }
          if (!sink.write(buf.data(), static_cast<std::size_t>(n))) return false;  // client gone
          offset += static_cast<std::size_t>(n);
          length -= static_cast<std::size_t>(n);
        }
        return true;
      });
}

// A path below root, or nothing if the request tries to leave it.
std::optional<fs::path> inside(const fs::path& root, std::string_view rel) {
  if (rel.empty() || rel.find("..") != std::string_view::npos || rel.front() == '/') return {};
  fs::path p = root / fs::path(std::string(rel));
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) return {};
  return p;
}

// What the terminal and the page's banner show: a file that is wrong, one that is required and
// missing, or one that is fine but has something to say (an interrupted run's stats.json).
bool worth_saying(const FileCheck& c) {
  return c.status == "ok" ? c.message != "ok" : c.required || c.status != "missing";
}

json run_json(const fs::path& dir, const std::vector<FileCheck>& checks) {
  json files = json::object();
  json problems = json::array();
  for (const auto& c : checks) {
    files[c.name] = {
        {"status", c.status}, {"message", c.message}, {"size", c.size}, {"required", c.required}};
    if (worth_saying(c)) problems.push_back(c.name + ": " + c.message);
  }
  std::error_code ec;
  return {{"dir", fs::absolute(dir, ec).lexically_normal().string()},
          {"files", files},
          {"problems", problems}};
}

struct Options {
  fs::path dir, profile, assets;
  int port = 0;
};

// argv[0] is "view". Nothing after --help.
std::optional<Options> parse(int argc, char** argv) {
  Options o;
  std::string dir, port, profile, assets;
  CLI::App app(
      "Serve the Simulation Viewer for the run whose output directory is OUTDIR (what 'uavwarp "
      "run CONFIG --out OUTDIR' wrote) on http://127.0.0.1:PORT/ until Ctrl-C.",
      "uavwarp view");
  app.footer(
      "exit status: 0 stopped by Ctrl-C, 1 could not listen, 2 bad usage or no such "
      "directory");
  app.add_option("OUTDIR", dir, "a run's output directory")->required();
  app.add_option("--port", port,
                 "port to listen on; 0 (the default) picks a free one, printed at start")
      ->type_name("N");
  app.add_option("--profile", profile,
                 "the --profile CSV of the run (default: OUTDIR/profile.csv when present)")
      ->type_name("FILE");
  app.add_option("--assets", assets,
                 "the viewer's files (default: the source tree's tools/viewer, or "
                 "$UAVWARP_VIEWER_DIR)")
      ->type_name("DIR");
  if (uwcli::parse(app, argc, argv)) return std::nullopt;
  if (app.count("--port") != 0) {
    char* end = nullptr;
    errno = 0;
    const long p = std::strtol(port.c_str(), &end, 10);
    if (port.empty() || *end != '\0' || errno != 0 || p < 0 || p > 65535)
      throw UsageError("--port " + port + ": expected a port number 0-65535" +
                       uwcli::see_help(app));
    o.port = static_cast<int>(p);
  }
  if (app.count("--profile") != 0) uwcli::require_path(profile, "--profile", app);
  if (app.count("--assets") != 0) uwcli::require_path(assets, "--assets", app);
  o.dir = dir;
  o.profile = profile;
  o.assets = assets;
  std::error_code ec;
  if (!fs::is_directory(o.dir, ec))
    throw UsageError("OUTDIR " + o.dir.string() + ": no such directory");
  if (o.assets.empty()) {
    const char* env = std::getenv("UAVWARP_VIEWER_DIR");
    o.assets = env && *env ? fs::path(env) : uwcli::data_path(UAVWARP_VIEWER_DIR, "viewer");
  }
  if (!fs::is_regular_file(o.assets / "src" / "index.html", ec))
    throw UsageError("--assets " + o.assets.string() +
                     ": no viewer there (expected src/index.html; set --assets or "
                     "UAVWARP_VIEWER_DIR to the source tree's tools/viewer)");
  if (!fs::is_regular_file(o.assets / "node_modules" / "uplot" / "dist" / "uPlot.iife.min.js", ec))
    throw UsageError(o.assets.string() +
                     ": the vendored npm assets are missing (run 'bash tools/dev.sh deps', "
                     "which runs 'npm ci' in tools/viewer)");
  if (!o.profile.empty() && !fs::is_regular_file(o.profile, ec))
    throw UsageError("--profile " + o.profile.string() + ": no such file");
  return o;
}

}  // namespace

std::vector<FileCheck> check_run_dir(const fs::path& dir, const fs::path& profile) {
  struct Spec {
    std::string name;
    bool required;
    std::vector<std::string_view> columns;  // CSV columns, or JSON keys
  };
  const std::vector<Spec> specs = {
      {"summary.json", true, {"asc_seconds", "uavs", "targets", "config"}},
      {"trajectory.bin", true, {}},
      {"stats.json", false, {"mode", "threads", "lps", "events_committed"}},
      {"utility.csv", false, {"time", "utility", "targets_found", "targets_emptied"}},
      {"targets.csv", false, {"target", "mobile", "found_time", "emptied_time", "served_by"}},
      {"uavs.csv", false, {"uav", "nt_seconds", "services"}},
      {"collisions.csv", false, {"time", "uav", "obstacle"}},
      {"profile.csv",
       false,
       {"round", "wall_s", "gvt", "kind", "id", "worker", "processed", "committed", "rolled_back",
        "rollbacks"}},
  };
  std::vector<FileCheck> out;
  for (const auto& s : specs) {
    FileCheck c;
    c.name = s.name;
    c.required = s.required;
    c.path = s.name == "profile.csv" && !profile.empty() ? profile : dir / s.name;
    std::error_code ec;
    if (const std::string why = unreadable(c.path); !why.empty()) {
      c.status = "unreadable";
      c.message = why;
      out.push_back(std::move(c));
      continue;
    }
    if (!fs::is_regular_file(c.path, ec)) {
      c.status = "missing";
      c.message =
          s.name == "profile.csv"
              ? "no kernel profile (run with --mode optimistic --profile OUTDIR/profile.csv)"
              : "missing from " + dir.string();
      out.push_back(std::move(c));
      continue;
    }
    c.size = fs::file_size(c.path, ec);
    if (ec) {  // gone since the line above
      c.status = "missing";
      c.message = "missing from " + dir.string() + " (" + ec.message() + ")";
      c.size = 0;
      out.push_back(std::move(c));
      continue;
    }
    const std::string why = s.name == "trajectory.bin"      ? check_trajectory(c.path, c.size)
                            : c.path.extension() == ".json" ? check_json(c.path, s.columns)
                                                            : check_csv(c.path, s.columns);
    c.status = why.empty() ? "ok" : "malformed";
    c.message = why.empty() ? "ok" : why;
    out.push_back(std::move(c));
  }
  // Only the UAV model writes a mission (summary, trajectory, CSVs). A run of another model
  // (PHOLD) still has a profile and statistics to show, so its missing mission is not a problem.
  const auto stats = std::find_if(out.begin(), out.end(),
                                  [](const FileCheck& c) { return c.name == "stats.json"; });
  if (stats != out.end() && stats->status == "ok") {
    // Parsed again, not trusted from the check: the file may have changed in between, and a
    // check that throws would take the whole page (or, at start, the server) down with it.
    const json j = json::parse(read_all(stats->path), nullptr, false);
    const auto model = j.is_object() && j.contains("model") && j["model"].is_string()
                           ? j["model"].get<std::string>()
                           : std::string("uav");
    if (model != "uav")
      for (auto& c : out)
        if (c.required && c.status == "missing") {
          c.required = false;
          c.message = "not written by the " + model + " model";
        }
    // An interrupted run wrote its streams up to where it stopped, and no result files.
    if (j.is_object() && j.contains("status") && j["status"] == "interrupted") {
      const std::string at = j.contains("gvt_reached") && j["gvt_reached"].is_number()
                                 ? std::to_string(j["gvt_reached"].get<double>())
                                 : std::string("?");
      for (auto& c : out)
        if (c.status == "missing" && c.name != "profile.csv") {
          c.required = false;
          c.message = "not written: the run was interrupted at simulated time " + at;
        }
      stats->message = "the run was interrupted at simulated time " + at +
                       ": its files hold what was committed before it";
      std::error_code ec;
      if (fs::exists(fs::path(dir) / "checkpoints" / "run.json", ec))
        stats->message +=
            "; continue it with: uavwarp resume " + (fs::path(dir) / "checkpoints").string();
    }
  }
  return out;
}

int view_main(int argc, char** argv) {
  Options o;
  try {
    auto parsed = parse(argc, argv);
    if (!parsed) return 0;
    o = std::move(*parsed);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "uavwarp view: %s\n", e.what());
    return 2;
  }
  auto checks = check_run_dir(o.dir, o.profile);
  for (const auto& c : checks)
    if (worth_saying(c))
      std::fprintf(stderr, "uavwarp view: %s: %s: %s\n", c.path.string().c_str(), c.status.c_str(),
                   c.message.c_str());

  httplib::Server svr;
  const fs::path src = o.assets / "src";
  const fs::path vendor = o.assets / "node_modules" / "uplot" / "dist";
  svr.Get("/", [&](const httplib::Request& req, httplib::Response& res) {
    serve_file(src / "index.html", req, res);
  });
  svr.Get(R"(/app/(.+))", [&](const httplib::Request& req, httplib::Response& res) {
    if (auto p = inside(src, req.matches[1].str()))
      serve_file(*p, req, res);
    else
      res.status = 404;
  });
  svr.Get(R"(/vendor/(uPlot\.iife\.min\.js|uPlot\.min\.css))",
          [&](const httplib::Request& req, httplib::Response& res) {
            serve_file(vendor / req.matches[1].str(), req, res);
          });
  // Checked again on every load, so a page reload after re-running into OUTDIR sees the new run.
  svr.Get("/api/run", [&](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    // Replaced, not thrown on: a parse error quotes the file's bytes, which need not be UTF-8.
    res.set_content(run_json(o.dir, check_run_dir(o.dir, o.profile))
                        .dump(-1, ' ', false, json::error_handler_t::replace),
                    "application/json");
  });
  svr.Get(R"(/run/([a-z_]+\.(json|csv|bin)))",
          [&](const httplib::Request& req, httplib::Response& res) {
            for (const auto& c : checks)
              if (c.name == req.matches[1].str()) return serve_file(c.path, req, res);
            res.status = 404;
          });
  // What the page found wrong while reading a file, echoed on the terminal.
  svr.Post("/api/problem", [](const httplib::Request& req, httplib::Response& res) {
    std::fprintf(stderr, "uavwarp view: page: %.*s\n",
                 static_cast<int>(std::min<std::size_t>(req.body.size(), 2000)), req.body.c_str());
    res.status = 204;
  });

  // httplib 0.11 sends with no MSG_NOSIGNAL, so a write to a socket the browser has closed (a
  // fetch cancelled mid-file, a tab closed) would raise SIGPIPE, whose default kills the server.
  // Ignored, the write fails with EPIPE and only that connection ends.
  ::signal(SIGPIPE, SIG_IGN);

  // Block the stop signals before httplib starts its threads, so only sigwait below sees them.
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGINT);
  sigaddset(&stop, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop, nullptr);

  const char* host = "127.0.0.1";
  int port = o.port;
  if (port == 0) {
    port = svr.bind_to_any_port(host);
    if (port < 0) port = -1;
  } else if (!svr.bind_to_port(host, port)) {
    port = -1;
  }
  if (port < 0) {
    std::fprintf(stderr, "uavwarp view: cannot listen on %s:%d: %s\n", host, o.port,
                 o.port ? "port in use or not allowed" : "no free port");
    return 1;
  }
  std::atomic<bool> listen_returned{false};
  std::thread server([&] {
    svr.listen_after_bind();
    listen_returned = true;
  });
  std::printf("uavwarp view: %s at http://%s:%d/ (Ctrl-C to stop)\n",
              fs::absolute(o.dir).lexically_normal().string().c_str(), host, port);
  std::fflush(stdout);
  int sig = 0;
  sigwait(&stop, &sig);
  // httplib's stop() before its listen loop has begun is lost, and join() would then wait forever
  // (a Ctrl-C a moment after the start: the viewer test under ASan hung there).
  while (!svr.is_running() && !listen_returned)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  svr.stop();
  server.join();
  std::printf("uavwarp view: stopped\n");
  return 0;
}

// ---- the live view ----

struct LiveView::Impl {
  httplib::Server svr;
  std::thread thread;
  std::atomic<bool> listen_returned{false};
  int port = -1;
  std::mutex mu;  // the fields below
  std::string status = "running", kernel = "null", model = "{}";
  // (wall s, GVT, lag, committed) at each report: a page opened late still draws the whole run.
  std::vector<std::array<double, 4>> history;
};

LiveView::LiveView(int port) : impl_(std::make_unique<Impl>()) {
  const char* env = std::getenv("UAVWARP_VIEWER_DIR");
  const fs::path assets =
      env && *env ? fs::path(env) : uwcli::data_path(UAVWARP_VIEWER_DIR, "viewer");
  const fs::path src = assets / "src";
  std::error_code ec;
  if (!fs::is_regular_file(src / "live.html", ec))
    throw std::runtime_error("--serve: no live view at " + src.string() +
                             " (expected live.html; set UAVWARP_VIEWER_DIR to the source "
                             "tree's tools/viewer)");
  Impl& im = *impl_;
  im.svr.Get("/", [src](const httplib::Request& req, httplib::Response& res) {
    serve_file(src / "live.html", req, res);
  });
  im.svr.Get(R"(/app/(.+))", [src](const httplib::Request& req, httplib::Response& res) {
    if (auto p = inside(src, req.matches[1].str()))
      serve_file(*p, req, res);
    else
      res.status = 404;
  });
  im.svr.Get("/api/live", [&im](const httplib::Request&, httplib::Response& res) {
    std::string body;
    {
      std::lock_guard lock(im.mu);
      body.reserve(im.model.size() + im.kernel.size() + im.history.size() * 64 + 64);
      body += "{\"status\":\"" + im.status + "\",\"kernel\":" + im.kernel + ",\"history\":[";
      char buf[160];
      for (std::size_t i = 0; i < im.history.size(); ++i) {
        const auto& h = im.history[i];
        std::snprintf(buf, sizeof buf, "%s[%.17g,%.17g,%.17g,%.0f]", i ? "," : "", h[0], h[1], h[2],
                      h[3]);
        body += buf;
      }
      body += "],\"model\":" + im.model + "}";
    }
    res.set_header("Cache-Control", "no-store");
    res.set_content(body, "application/json");
  });
  ::signal(SIGPIPE, SIG_IGN);  // as in view_main: a closed tab must not end the run
  const char* host = "127.0.0.1";
  im.port =
      port == 0 ? im.svr.bind_to_any_port(host) : (im.svr.bind_to_port(host, port) ? port : -1);
  if (im.port < 0)
    throw std::runtime_error("--serve " + std::to_string(port) + ": cannot listen on " + host +
                             (port ? ": port in use or not allowed" : ": no free port"));
  im.thread = std::thread([&im] {
    im.svr.listen_after_bind();
    im.listen_returned = true;
  });
}

LiveView::~LiveView() {
  Impl& im = *impl_;
  // stop() before the listen loop has begun is lost (view_main says why): wait for it first.
  while (!im.svr.is_running() && !im.listen_returned)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  im.svr.stop();
  im.thread.join();
}

int LiveView::port() const {
  return impl_->port;
}

void LiveView::update(const json& kernel, std::string model) {
  std::string text = kernel.dump();
  Impl& im = *impl_;
  std::lock_guard lock(im.mu);
  im.kernel = std::move(text);
  im.model = std::move(model);
  if (kernel.is_object() && im.history.size() < 100000)
    im.history.push_back({kernel.value("wall_seconds", 0.0), kernel.value("gvt", 0.0),
                          kernel.value("lag", 0.0),
                          static_cast<double>(kernel.value("committed", std::uint64_t{0}))});
}

void LiveView::finish(const std::string& status) {
  std::lock_guard lock(impl_->mu);
  impl_->status = status;
}

}  // namespace uavwarp::view
