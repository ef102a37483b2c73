#include "api/errors.hpp"

#include <sqlite3.h>

#include <charconv>

#include "db/sqlite.hpp"
#include "db/run_store.hpp"
#include "json/experiment_json.hpp"
#include "runs/run_manager.hpp"

namespace pealab::api {

using http::Response;

Response error_response(std::exception_ptr error) {
  Response res;
  try {
    std::rethrow_exception(error);
  } catch (const ApiError& e) {
    res = Response::error(e.status(), e.what(), e.field());
    if (e.status() == 503) res.headers.emplace_back("Retry-After", "1");
  } catch (const json::ConfigError& e) {
    res = Response::error(400, e.what(), e.field());
  } catch (const db::DiskFull& e) {  // nothing new fits; deletes and final states still do
    res = Response::error(507, e.what());
  } catch (const db::Unavailable& e) {  // read-only, degraded: say why, not a 500
    res = Response::error(503, e.what());
  } catch (const db::CorruptTrace& e) {  // never served silently
    res = Response::error(500, e.what());
  } catch (const db::DbError& e) {
    if ((e.code() & 0xff) == SQLITE_FULL)  // nothing was stored; deletes still work (the reserve)
      res = Response::error(507, std::string("the disk is full, nothing was stored (delete runs to make room): ") + e.what());
    else
      res = Response::error(500, std::string("database error: ") + e.what());
  } catch (const runs::QueueFull& e) {
    res = Response::error(503, e.what());
    res.headers.emplace_back("Retry-After", "5");
  } catch (const std::exception& e) {
    res = Response::error(500, std::string("internal error: ") + e.what());
  }
  return res;
}

std::int64_t parse_id(const std::string& segment, const char* what) {
  std::int64_t id = 0;
  const auto res = std::from_chars(segment.data(), segment.data() + segment.size(), id);
  if (segment.empty() || res.ec != std::errc() || res.ptr != segment.data() + segment.size() || id <= 0 ||
      segment[0] == '+' || segment[0] == '0')
    throw ApiError(404, std::string("no ") + what + " '" + segment + "'");
  return id;
}

Response no_content() {
  Response r;
  r.status = 204;
  r.content_type.clear();
  return r;
}

}  // namespace pealab::api
