#pragma once
// How a handler refuses: ApiError (a status and the JSON path at fault), and the one place every
// exception becomes an HTTP answer.
#include <exception>
#include <stdexcept>
#include <string>

#include "http/message.hpp"
#include "http/router.hpp"

namespace pealab::api {

/// A refusal with its HTTP status and (maybe) the JSON path at fault.
class ApiError : public std::runtime_error {
 public:
  ApiError(unsigned status, const std::string& message, std::string field = "")
      : std::runtime_error(message), status_(status), field_(std::move(field)) {}
  unsigned status() const noexcept { return status_; }
  const std::string& field() const noexcept { return field_; }

 private:
  unsigned status_;
  std::string field_;
};

/// The API's error answer for an exception thrown by a handler: ApiError (its status), a config
/// error (400 naming the field), an unavailable store (503), a full disk (507), a full queue
/// (503 + Retry-After), a corrupt trace or anything else (500).
http::Response error_response(std::exception_ptr error);

/// Wraps a synchronous handler `Response f(req, params)`: exceptions become error_response().
template <class F>
http::Handler sync(F f) {
  return [f](const http::Request& req, const http::PathParams& params, http::Respond respond) {
    http::Response res;
    try {
      res = f(req, params);
    } catch (...) {
      res = error_response(std::current_exception());
    }
    respond(std::move(res));
  };
}

/// Parses an id path segment (digits only, no leading zero); throws ApiError 404 "no <what> '<segment>'".
std::int64_t parse_id(const std::string& segment, const char* what = "run");

/// 204 No Content.
http::Response no_content();

}  // namespace pealab::api
