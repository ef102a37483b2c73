// POST /api/suites/paper and GET /api/suites/{id}.
#include "api/api.hpp"

namespace pealab::api {

http::Response Api::create_suite(const http::Request&) const {
  throw ApiError(501, "the paper suite is not wired yet");
}

http::Response Api::get_suite(std::int64_t id) const {
  throw ApiError(404, "no suite " + std::to_string(id));
}

}  // namespace pealab::api
