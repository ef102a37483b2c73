#pragma once
// All the network side knows of the application: where a request runs, its answer, and for a
// WebSocket upgrade the stream that will feed the session. server/http includes nothing of the
// application (api/, runs/, db/); the application implements this interface.
#include <memory>
#include <optional>

#include "http/message.hpp"
#include "http/router.hpp"
#include "http/stream.hpp"

namespace pealab::http {

/// What an upgrade request gets: a refusal (an HTTP answer), or the stream to run.
struct StreamOpening {
  std::optional<Response> refusal;
  std::unique_ptr<Stream> stream;
};

class Service {
 public:
  virtual ~Service() = default;
  /// Where `req` is handled: inline on the network thread, or on one of the work pools.
  virtual Lane lane(const Request& req) const = 0;
  /// Answers one request: exactly one call of `respond`, from any thread.
  virtual void handle(const Request& req, Respond respond) const = 0;
  /// An upgrade request (called on the pool of lane(req)): its refusal, or its stream.
  virtual StreamOpening open_stream(const Request& req) const = 0;
};

}  // namespace pealab::http
