// The viewer's server: static assets from tools/viewer/, the run's files under /run/ (with HTTP
// Range, so the page can seek in a trajectory too big to load whole), and /api/run with the
// result of checking every file, so a broken run directory is explained, not a blank page.
#include "view.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <httplib.h>
#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string_view>
#include <thread>

#ifndef UAVWARP_VIEWER_DIR
#define UAVWARP_VIEWER_DIR ""
#endif

namespace uavwarp::view {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kHelp =
    R"(usage: uavwarp view OUTDIR [--port N] [--profile FILE.csv] [--assets DIR]

Serves the Simulation Viewer for the run whose output directory is OUTDIR (what
'uavwarp run CONFIG --out OUTDIR' wrote) on http://127.0.0.1:PORT/ until Ctrl-C.

  --port N           port to listen on; 0 (the default) picks a free one, printed at start
  --profile FILE     the --profile CSV of the run (default: OUTDIR/profile.csv when present)
  --assets DIR       the viewer's files (default: the source tree's tools/viewer, or
                     $UAVWARP_VIEWER_DIR)
  -h, --help         this help

exit status: 0 stopped by Ctrl-C, 1 could not listen, 2 bad usage or no such directory
)";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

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

// Streams a file through httplib's content provider, which answers Range requests by asking for
// just those bytes: the page can read one frame of a large trajectory without the whole file.
void serve_file(const fs::path& p, httplib::Response& res) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  std::error_code ec;
  const auto size = fs::file_size(p, ec);
  if (fd < 0 || ec) {
    if (fd >= 0) ::close(fd);
    res.status = 404;
    res.set_content("cannot read " + p.string(), "text/plain");
    return;
  }
  // The provider may run after this handler returns (and once per range), so it owns the fd.
  auto file = std::make_shared<Fd>(fd);
  res.set_header("Cache-Control", "no-store");
  res.set_content_provider(static_cast<std::size_t>(size), std::string(mime_type(p)),
                           [file](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                             std::array<char, 1 << 16> buf;
                             while (length > 0) {
                               const auto n =
                                   ::pread(file->fd, buf.data(), std::min(length, buf.size()),
                                           static_cast<off_t>(offset));
                               if (n <= 0) return false;
                               sink.write(buf.data(), static_cast<std::size_t>(n));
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

json run_json(const fs::path& dir, const std::vector<FileCheck>& checks) {
  json files = json::object();
  json problems = json::array();
  for (const auto& c : checks) {
    files[c.name] = {
        {"status", c.status}, {"message", c.message}, {"size", c.size}, {"required", c.required}};
    if (c.status != "ok" && (c.required || c.status == "malformed"))
      problems.push_back(c.name + ": " + c.message);
  }
  return {{"dir", fs::absolute(dir).lexically_normal().string()},
          {"files", files},
          {"problems", problems}};
}

struct Options {
  fs::path dir, profile, assets;
  int port = 0;
};

Options parse(int argc, char** argv) {
  Options o;
  const std::string see = " (see 'uavwarp view --help')";
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    std::optional<std::string> value;
    if (a.rfind("--", 0) == 0)
      if (const auto eq = a.find('='); eq != std::string::npos) {
        value = a.substr(eq + 1);
        a.resize(eq);
      }
    if (a == "-h" || a == "--help") throw UsageError("");
    if (a == "--port" || a == "--profile" || a == "--assets") {
      if (!value) {
        if (i + 1 >= argc) throw UsageError("option '" + a + "' needs a value" + see);
        value = argv[++i];
      }
      if (a == "--port") {
        char* end = nullptr;
        errno = 0;
        const long p = std::strtol(value->c_str(), &end, 10);
        if (value->empty() || *end != '\0' || errno != 0 || p < 0 || p > 65535)
          throw UsageError("--port " + *value + ": expected a port number 0-65535" + see);
        o.port = static_cast<int>(p);
      } else {
        if (value->empty()) throw UsageError("option '" + a + "' needs a non-empty path" + see);
        (a == "--profile" ? o.profile : o.assets) = *value;
      }
    } else if (a.rfind("-", 0) == 0) {
      throw UsageError("unknown option '" + a + "'" + see);
    } else if (o.dir.empty()) {
      o.dir = a;
    } else {
      throw UsageError("unexpected argument '" + a + "': one OUTDIR only" + see);
    }
  }
  if (o.dir.empty()) throw UsageError("missing OUTDIR" + see);
  std::error_code ec;
  if (!fs::is_directory(o.dir, ec))
    throw UsageError("OUTDIR " + o.dir.string() + ": no such directory");
  if (o.assets.empty()) {
    const char* env = std::getenv("UAVWARP_VIEWER_DIR");
    o.assets = env && *env ? env : UAVWARP_VIEWER_DIR;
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
    const auto model = json::parse(read_all(stats->path)).value("model", std::string("uav"));
    if (model != "uav")
      for (auto& c : out)
        if (c.required && c.status == "missing") {
          c.required = false;
          c.message = "not written by the " + model + " model";
        }
  }
  return out;
}

int view_main(int argc, char** argv) {
  Options o;
  try {
    o = parse(argc, argv);
  } catch (const UsageError& e) {
    if (*e.what() == '\0') {
      std::fputs(kHelp, stdout);
      return 0;
    }
    std::fprintf(stderr, "uavwarp view: %s\n", e.what());
    return 2;
  }
  auto checks = check_run_dir(o.dir, o.profile);
  for (const auto& c : checks)
    if (c.status == "malformed" || (c.status == "missing" && c.required))
      std::fprintf(stderr, "uavwarp view: %s: %s: %s\n", c.path.string().c_str(), c.status.c_str(),
                   c.message.c_str());

  httplib::Server svr;
  const fs::path src = o.assets / "src";
  const fs::path vendor = o.assets / "node_modules" / "uplot" / "dist";
  svr.Get("/", [&](const httplib::Request&, httplib::Response& res) {
    serve_file(src / "index.html", res);
  });
  svr.Get(R"(/app/(.+))", [&](const httplib::Request& req, httplib::Response& res) {
    if (auto p = inside(src, req.matches[1].str()))
      serve_file(*p, res);
    else
      res.status = 404;
  });
  svr.Get(R"(/vendor/(uPlot\.iife\.min\.js|uPlot\.min\.css))",
          [&](const httplib::Request& req, httplib::Response& res) {
            serve_file(vendor / req.matches[1].str(), res);
          });
  // Checked again on every load, so a page reload after re-running into OUTDIR sees the new run.
  svr.Get("/api/run", [&](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(run_json(o.dir, check_run_dir(o.dir, o.profile)).dump(), "application/json");
  });
  svr.Get(R"(/run/([a-z_]+\.(json|csv|bin)))",
          [&](const httplib::Request& req, httplib::Response& res) {
            for (const auto& c : checks)
              if (c.name == req.matches[1].str()) return serve_file(c.path, res);
            res.status = 404;
          });
  // What the page found wrong while reading a file, echoed on the terminal.
  svr.Post("/api/problem", [](const httplib::Request& req, httplib::Response& res) {
    std::fprintf(stderr, "uavwarp view: page: %.*s\n",
                 static_cast<int>(std::min<std::size_t>(req.body.size(), 2000)), req.body.c_str());
    res.status = 204;
  });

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
  std::thread server([&] { svr.listen_after_bind(); });
  std::printf("uavwarp view: %s at http://%s:%d/ (Ctrl-C to stop)\n",
              fs::absolute(o.dir).lexically_normal().string().c_str(), host, port);
  std::fflush(stdout);
  int sig = 0;
  sigwait(&stop, &sig);
  svr.stop();
  server.join();
  std::printf("uavwarp view: stopped\n");
  return 0;
}

}  // namespace uavwarp::view
