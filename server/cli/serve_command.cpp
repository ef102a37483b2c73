// pealab serve: the lab server (REST + WebSocket + static web UI) over the run store.
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <malloc.h>
#include <sys/file.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <pthread.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <thread>

#include <boost/asio/ip/address.hpp>

#include "api/api.hpp"
#include "api/routes.hpp"
#include "api/submission.hpp"
#include "cli/admin_reload.hpp"
#include "cli/commands.hpp"
#include "cli/web_root.hpp"
#include "db/run_store.hpp"
#include "db/sqlite.hpp"
#include "http/server.hpp"
#include "plugins/plugin_loader.hpp"
#include "runs/run_manager.hpp"
#include "stages/stage_registry.hpp"
#include "studies/study_manager.hpp"
#include "studies/tune_manager.hpp"

namespace pealab::cli {

namespace {

struct ServeOptions {
  std::string listen = "127.0.0.1:8080";
  std::string db = "data/pealab.db";
  int workers = 2;
  int threads = 2;
  std::string token_file;
  std::vector<std::string> allow_origins;
  std::vector<std::string> allow_hosts;
  std::string web_root;  // empty: find_web_root() (next to the binary, else the source web/)
  std::size_t max_body = 1 << 20;
  std::size_t max_queue = 256;
  std::size_t max_connections = 256;
  std::size_t max_connections_per_ip = 32;
  double ws_budget_mb = 64;
  double answer_budget_mb = 512;
  bool generate_token = false;
  double max_values = 40e6;
  double max_response_values = 10e6;
  double max_work = 2e7;
  double max_realtime_s = 3600;
  std::int64_t max_events = 1000;
  double integrity_check_s = 600;  ///< between two PRAGMA quick_check runs while serving (0: none)
  std::string log_level = "info";
  std::string stages_file;  ///< the admin's stages (none: the simulated stage only)
  int rt_priority = 0;
  int rt_cpu = -1;
  bool no_mlock = false;
  std::string plugins_dir;  ///< controller plugins (*.so) named by the admin; trusted code
};

bool split_listen(const std::string& s, std::string& host, unsigned short& port) {
  const auto colon = s.rfind(':');
  if (colon == std::string::npos) return false;
  host = s.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (host.empty() || host == "localhost") host = "127.0.0.1";
  try {
    const int p = std::stoi(s.substr(colon + 1));
    if (p < 0 || p > 65535) return false;
    port = static_cast<unsigned short>(p);
  } catch (...) {
    return false;
  }
  return true;
}

// An exclusive flock on `<db>.lock`, held (fd left open) for the life of the process; the kernel
// drops it when the process dies, also on kill -9. Returns false and sets `error` when another
// `pealab serve` holds it (its pid is written in the file) or the file cannot be opened.
bool lock_database(const std::string& db, std::string& error) {
  const std::string path = db + ".lock";
  int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);  // read-only file system: still lockable
  if (fd < 0) {
    error = "cannot open the lock file '" + path + "': " + std::strerror(errno);
    return false;
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    if (err == EWOULDBLOCK) {
      char buf[32] = {};
      const auto n = ::pread(fd, buf, sizeof buf - 1, 0);
      std::string pid = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
      while (!pid.empty() && std::isspace(static_cast<unsigned char>(pid.back()))) pid.pop_back();
      error = "database " + db + " is in use by another pealab serve (pid " + (pid.empty() ? "unknown" : pid) +
              "; lock file " + path + ")";
    } else {
      error = "cannot lock '" + path + "': " + std::strerror(err);
    }
    ::close(fd);
    return false;
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    // The lock holds anyway; only the pid in the message of a second server would be missing.
  }
  return true;  // fd stays open on purpose: the lock lives as long as the process
}

// The same lock on the database file itself: a deleted or recreated lock file must not let a
// second server in. (flock locks are apart from SQLite's POSIX record locks on Linux; the fd
// stays open for the life of the process, so closing it never drops SQLite's locks.)
bool lock_database_file(const std::string& db, std::string& error) {
  int fd = ::open(db.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) fd = ::open(db.c_str(), O_RDONLY | O_CLOEXEC);  // a read-only file: still lockable
  if (fd < 0) {
    error = "cannot open the database '" + db + "': " + std::strerror(errno);
    return false;
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    error = errno == EWOULDBLOCK ? "database " + db + " is in use by another pealab serve (it holds a lock on the file)"
                                 : "cannot lock '" + db + "': " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  return true;
}

// A token file others can read is a token others know: refuse it (as ssh refuses such keys).
bool private_file(const std::string& path, std::string& error) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return true;  // the read below reports a missing file
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    error = "the token file '" + path + "' is readable or writable by other users (mode " + mode +
            "): run `chmod 600 " + path + "`";
    return false;
  }
  return true;
}

// --generate-token: on first start (no file yet), 32 random bytes as 64 hex digits, written
// with mode 0600 (O_EXCL: never overwrites), and shown once on stdout, as notebook servers do.
bool generate_token_file(const std::string& path, std::string& error) {
  if (std::filesystem::exists(path)) return true;  // keep the token of earlier starts
  unsigned char raw[32];
  std::size_t got = 0;
  while (got < sizeof raw) {
    const auto n = ::getrandom(raw + got, sizeof raw - got, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      error = std::string("cannot generate a token: getrandom: ") + std::strerror(errno);
      return false;
    }
    got += static_cast<std::size_t>(n);
  }
  std::string token;
  static const char* hex = "0123456789abcdef";
  for (unsigned char c : raw) {
    token.push_back(hex[c >> 4]);
    token.push_back(hex[c & 15]);
  }
  std::error_code ec;
  if (const auto dir = std::filesystem::path(path).parent_path(); !dir.empty())
    std::filesystem::create_directories(dir, ec);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) {
    if (errno == EEXIST) return true;  // another start made it meanwhile
    error = "cannot create the token file '" + path + "': " + std::strerror(errno);
    return false;
  }
  const std::string line = token + "\n";
  const bool ok = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size()) && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok) {
    error = "cannot write the token file '" + path + "'";
    std::filesystem::remove(path, ec);
    return false;
  }
  std::cout << "pealab serve: generated an access token in " << path << " (mode 0600; shown only this once):\n"
            << "    " << token << "\n"
            << "  send it as Authorization: Bearer <token>, or paste it into the dashboard's token prompt"
            << std::endl;
  return true;
}

int serve(const ServeOptions& o) {
  // Signals are taken by sigwait() in this thread: block them before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGHUP);  // reload (AdminReload), taken by the same sigwait(): no handler runs
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  // Large answers (tens of MB of columns and JSON) are freed after each request; a fixed mmap
  // threshold hands such blocks back to the kernel at once instead of letting glibc raise the
  // threshold and keep them in the heap (RSS that never comes down; design/architecture.md "Under load").
  mallopt(M_MMAP_THRESHOLD, 1 << 20);

  auto log = spdlog::stdout_logger_mt("pealab");
  log->set_pattern("%Y-%m-%dT%H:%M:%S.%eZ %l %v", spdlog::pattern_time_type::utc);
  log->set_level(spdlog::level::from_str(o.log_level));
  log->flush_on(spdlog::level::info);

  std::string host;
  unsigned short port = 0;
  if (!split_listen(o.listen, host, port)) {
    std::cerr << "pealab serve: --listen expects HOST:PORT, got '" << o.listen << "'\n";
    return kExitBadInput;
  }
  boost::system::error_code ec;
  const auto addr = boost::asio::ip::make_address(host, ec);
  if (ec) {
    std::cerr << "pealab serve: '" << host << "' is not an IP address\n";
    return kExitBadInput;
  }
  std::string token;
  if (o.generate_token && o.token_file.empty()) {
    std::cerr << "pealab serve: --generate-token needs --token-file PATH (where to keep the token)\n";
    return kExitBadInput;
  }
  if (o.generate_token) {
    std::string error;
    if (!generate_token_file(o.token_file, error)) {
      std::cerr << "pealab serve: " << error << "\n";
      return kExitBadInput;
    }
  }
  if (!o.token_file.empty()) {
    if (std::string error; !private_file(o.token_file, error)) {
      std::cerr << "pealab serve: " << error << "\n";
      return kExitBadInput;
    }
    std::ifstream in(o.token_file);
    if (!in) {
      std::cerr << "pealab serve: cannot read the token file '" << o.token_file << "'\n";
      return kExitBadInput;
    }
    std::getline(in, token);
    while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) token.pop_back();
    while (!token.empty() && std::isspace(static_cast<unsigned char>(token.front()))) token.erase(0, 1);
    if (token.size() < 16) {
      std::cerr << "pealab serve: the token in '" << o.token_file << "' must be at least 16 characters\n";
      return kExitBadInput;
    }
  }
  if (!addr.is_loopback() && token.empty()) {
    std::cerr << "pealab serve: refusing to listen on " << host
              << " (not loopback) without --token-file: anyone on the network could run and delete experiments\n";
    return kExitBadInput;
  }

  // Stages: parsed and checked before anything else starts; any bad field is exit 2 naming it.
  std::unique_ptr<stages::StageRegistry> registry;
  if (!o.stages_file.empty()) {
    try {
      registry = std::make_unique<stages::StageRegistry>(stages::load_stages_file(o.stages_file));
    } catch (const json::ConfigError& e) {
      std::cerr << "pealab serve: --stages " << o.stages_file << ": " << e.what() << "\n";
      return kExitBadInput;
    }
  }
  if (!o.plugins_dir.empty()) {
    try {
      for (const auto& p : plugins::load_plugin_dir(o.plugins_dir))
        for (const auto& t : p.types) log->info("plugin loaded file={} sha256={} controller={}", p.file, p.sha256, t);
    } catch (const plugins::PluginError& e) {
      std::cerr << "pealab serve: " << e.what() << "\n";
      return kExitBadInput;
    }
  }

  try {
    if (const auto dir = std::filesystem::path(o.db).parent_path(); !dir.empty())
      std::filesystem::create_directories(dir);
    if (std::string error; !lock_database(o.db, error) || !lock_database_file(o.db, error)) {
      std::cerr << "pealab serve: " << error << "\n";
      return kExitBadInput;
    }
    db::RunStore::Options so;
    const http::PoolSizes pools;
    // Every pool thread and network thread may read at once.
    so.readers = std::max(2, o.threads) + pools.light_threads + pools.heavy_threads;
    so.version = PEALAB_VERSION;
    so.max_events = o.max_events;
    so.integrity_check_s = o.integrity_check_s;
    db::RunStore store(o.db, so);
    if (!store.startup_note().empty()) log->info("db {}", store.startup_note());
    if (const auto h = store.health(); h.status != "ok") {
      // Loud at start: the server serves what is stored, and every write answers 503 with this.
      log->error("db status={} reason=\"{}\" (writes answer 503)", h.status, h.reason);
      std::cerr << "pealab serve: WARNING: the database is " << h.status << ": " << h.reason
                << "; serving it read-only (writes answer 503)" << std::endl;
    }
    runs::RunManager::Options mo;
    mo.workers = std::max(1, o.workers);
    mo.max_queue = o.max_queue;
    runs::RunManager manager(store, mo);
    runs::RealtimeSetup rt;
    rt.priority = o.rt_priority;
    rt.cpu = o.rt_cpu;
    rt.lock_memory = !o.no_mlock;
    manager.attach_stages(registry.get(), rt);
    const int interrupted =
        manager.start("the server stopped before the run finished; marked at the next start");
    if (interrupted > 0) log->warn("db interrupted={} (runs left queued or running by the previous server)", interrupted);

    api::ApiOptions ao;
    ao.token = token;
    ao.allow_origins = o.allow_origins;
    ao.allow_hosts = o.allow_hosts;
    if (const auto c = o.listen.rfind(':'); c != std::string::npos) ao.allow_hosts.push_back(o.listen.substr(0, c));
    ao.allow_hosts.push_back(addr.to_string());
    ao.web_root = o.web_root;
    if (ao.web_root.empty()) {
      std::string tried;
      ao.web_root = cli::find_web_root(&tried);
      if (ao.web_root.empty()) {
        log->warn("serve web-root not found (tried {}): the dashboard answers 404; pass --web-root DIR", tried);
        ao.web_root = "web";
      }
    } else if (!cli::has_dashboard(ao.web_root)) {
      log->warn("serve web-root={} holds no index.html: the dashboard answers 404", ao.web_root);
    }
    ao.limits.max_values = o.max_values;
    if (registry) ao.limits.stages = registry->names();
    ao.max_response_values = o.max_response_values;
    ao.limits.max_work = o.max_work;
    ao.max_realtime_s = o.max_realtime_s;
    ao.max_events = o.max_events;
    // Studies and tuning jobs keep their rows in the same database file.
    // A rerun point of a study whose base names a gain preset: the saved presets, then the built-in ones.
    studies::StudyManager studies(store, manager, o.db, studies::StudyManager::Options{.presets = api::preset_lookup(store)});
    studies::TuneManager tune(store, manager, o.db, studies::TuneManager::Options{});
    AdminReload reloader(manager, o.stages_file, o.plugins_dir);
    api::Deps deps(store, manager, ao, &studies, &tune);
    deps.reload = [&reloader] { return reloader.reload("POST /api/admin/reload"); };
    api::Api api(ao, api::lab_routes(deps));
    reloader.on_plugins_loaded([&api] { api.refresh_document(); });  // new controller types in the document
    manager.set_on_stored([&store](std::int64_t id) { api::cache_suite_if_complete(store, id); });

    http::SessionLimits limits;
    limits.max_body = o.max_body;
    limits.max_connections = o.max_connections;
    limits.max_connections_per_ip = o.max_connections_per_ip;
    limits.ws_budget_bytes = static_cast<std::size_t>(o.ws_budget_mb * 1024 * 1024);
    limits.answer_budget_bytes = static_cast<std::size_t>(o.answer_budget_mb * 1024 * 1024);
    http::Server server(api, limits, log, o.threads, pools);
    const auto ep = server.listen(addr.to_string(), port);
    server.start();
    const std::string url = "http://" + (addr.is_v6() ? "[" + ep.address().to_string() + "]" : ep.address().to_string()) +
                            ":" + std::to_string(ep.port());
    log->info("serve listening={} db={} workers={} threads={} auth={} web={}", url, o.db, mo.workers, o.threads,
              token.empty() ? "off" : "token", ao.web_root);
    if (registry) {
      std::string list;
      for (const auto& n : registry->names()) list += (list.empty() ? "" : ",") + n;
      log->info("serve stages={} file={} rt_priority={} rt_cpu={} mlock={}", list, o.stages_file, o.rt_priority,
                o.rt_cpu, o.no_mlock ? "off" : "on");
    }
    std::cout << "pealab serve: listening on " << url << std::endl;

    // Signals arrive here synchronously (sigwait on a blocked set): the reload runs in this
    // thread like any code, not in a signal handler.
    int sig = 0;
    while (sigwait(&signals, &sig) == 0 && sig == SIGHUP) {
      const api::ReloadOutcome out = reloader.reload("SIGHUP");
      std::string why = out.status == 200 ? out.body.dump() : out.body.value("error", out.body.dump());
      if (why.rfind("reload refused: ", 0) == 0) why.erase(0, 16);
      std::cerr << "pealab serve: SIGHUP: reload " << (out.status == 200 ? "done: " : "refused: ") << why << std::endl;
    }
    log->info("serve signal={} draining: running runs stop and are stored, queued runs are marked interrupted",
              sig == SIGTERM ? "SIGTERM" : "SIGINT");
    server.stop_accepting();
    const int left = manager.shutdown(std::string("the server was shut down (") + (sig == SIGTERM ? "SIGTERM" : "SIGINT") + ")");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // final WebSocket messages go out
    server.stop();
    if (left > 0) {
      // A controller that never returns holds those threads: everything is stored and every
      // stage is safe; leave without the destructors that would wait for them.
      log->error("serve stopped leaving {} thread(s) inside a controller that did not return", left);
      log->flush();
      std::_Exit(0);
    }
    log->info("serve stopped");
    return 0;
  } catch (const db::DbError& e) {
    std::cerr << "pealab serve: database: " << e.what() << "\n";
    return 1;
  } catch (const boost::system::system_error& e) {
    std::cerr << "pealab serve: cannot listen on " << o.listen << ": " << e.code().message() << "\n";
    return 1;
  }
}

}  // namespace

void add_serve_command(CLI::App& app) {
  auto o = std::make_shared<ServeOptions>();
  auto* cmd = app.add_subcommand("serve", "Start the lab server: REST API, live WebSocket streams, web UI, SQLite run store");
  cmd->add_option("--listen", o->listen, "HOST:PORT to listen on (port 0 picks a free one)")->capture_default_str();
  cmd->add_option("--db", o->db, "SQLite database file (created with its directory if missing)")->capture_default_str();
  cmd->add_option("--workers", o->workers, "runs executing at once")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_option("--threads", o->threads, "HTTP/WebSocket I/O threads")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_option("--token-file", o->token_file,
                  "file holding the access token (mode 0600: refused when others can read it); then POST/PATCH/DELETE "
                  "and WebSockets need Authorization: Bearer <token>. Required to listen beyond loopback");
  cmd->add_option("--allow-origin", o->allow_origins,
                  "extra browser origin allowed for WebSockets and mutating requests, e.g. http://localhost:5173 (repeatable)");
  cmd->add_option("--allow-host", o->allow_hosts,
                  "extra name accepted in the Host header, e.g. lab.example.org (repeatable; any port). Always "
                  "accepted: 127.0.0.1, localhost, [::1], the --listen host and the hosts of --allow-origin; others get "
                  "421 (DNS rebinding)");
  cmd->add_option("--web-root", o->web_root,
                  "directory of the web UI's static files (default: found next to the binary, "
                  "<exe>/../share/pealab/web, <exe>/web or <exe>/../web, else the source tree's web/; a warning "
                  "at start when there is none)");
  cmd->add_option("--max-body", o->max_body, "largest request body in bytes (413 beyond)")->capture_default_str();
  cmd->add_option("--max-queue", o->max_queue, "queued runs before POST /api/runs answers 503")->capture_default_str();
  cmd->add_option("--max-connections", o->max_connections, "open connections before new ones get 503")->capture_default_str();
  cmd->add_option("--max-connections-per-ip", o->max_connections_per_ip,
                  "open connections from one client address before its new ones get 503")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  cmd->add_option("--ws-budget-mb", o->ws_budget_mb,
                  "MiB of WebSocket messages held for all viewers together; beyond, frames drop and the slowest "
                  "viewer is closed")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 65536.0));
  cmd->add_option("--answer-budget-mb", o->answer_budget_mb,
                  "MiB of HTTP answers being written, all clients together; beyond, trace and compare requests get "
                  "503 + Retry-After until slow readers have taken theirs (or their writes time out)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 65536.0));
  cmd->add_flag("--generate-token", o->generate_token,
                "with --token-file: when the file does not exist, create it (mode 0600) with a random token and "
                "print the token once");
  cmd->add_option("--max-values", o->max_values, "largest samples x channels of one run (8 bytes each)")->capture_default_str();
  cmd->add_option("--max-response-values", o->max_response_values,
                  "largest samples x channels of one trace or compare answer (413 beyond: narrow from/to, pick channels "
                  "or use max_points); answers reading over 1e6 values are built at most 2 at a time (503 beyond)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-work", o->max_work,
                  "largest samples x RK4 substeps of one run (CPU time; 400 naming duration or dt beyond)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-realtime-s", o->max_realtime_s,
                  "longest settle + duration of one realtime run in seconds (400 naming duration beyond)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-events", o->max_events,
                  "param and warning events stored per run (more are counted as dropped)")
      ->capture_default_str()
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1} << 40));
  cmd->add_option("--integrity-check-s", o->integrity_check_s,
                  "seconds between two PRAGMA quick_check runs of the database while serving (0: none; a check that "
                  "takes longer than 1% of this stretches it); damage found makes health degraded and stops writes")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e7));
  cmd->add_option("--stages", o->stages_file,
                  "JSON file of the lab's real stages (docs: guides/real-stages.md): address or device, calibration and "
                  "safety limits of each; experiments then name one with \"backend\": {\"type\": \"stage\", \"name\": ...}. "
                  "Read again by POST /api/admin/reload or SIGHUP while no run is queued or running (a file that does "
                  "not validate changes nothing)");
  cmd->add_option("--rt-priority", o->rt_priority,
                  "SCHED_FIFO priority (1..99) of a stage run's real-time thread; 0 = normal scheduling. Refused "
                  "without CAP_SYS_NICE / rtprio: the run goes on and its timing.setup_notes says so")
      ->capture_default_str()
      ->check(CLI::Range(0, 99));
  cmd->add_option("--rt-cpu", o->rt_cpu, "pin stage runs' real-time threads to this CPU (-1 = no pinning)")
      ->capture_default_str()
      ->check(CLI::Range(-1, 4095));
  cmd->add_flag("--no-mlock", o->no_mlock, "do not lock memory (mlockall) during stage runs");
  cmd->add_option("--plugins", o->plugins_dir,
                  "directory of controller plugins (*.so, see docs guides/own-controller.md); loaded at start, "
                  "refused with a message naming the file; plugins run in this process as trusted code. New files are "
                  "loaded by POST /api/admin/reload or SIGHUP; a loaded plugin is never unloaded (a changed file needs "
                  "a restart)");
  cmd->add_option("--log-level", o->log_level, "trace, debug, info, warn, error or off")->capture_default_str();
  cmd->callback([o] {
    const int rc = serve(*o);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace pealab::cli
