#pragma once
// The one place network errors are reported. Aborted operations, closed sockets and timeouts are
// the normal end of a connection, not worth a log line.
#include <boost/asio/error.hpp>
#include <boost/beast/core/error.hpp>
#include <boost/beast/core/stream_traits.hpp>
#include <boost/beast/http/error.hpp>
#include <boost/beast/websocket/error.hpp>
#include <spdlog/logger.h>

namespace pealab::http {

inline void fail(spdlog::logger& log, boost::beast::error_code ec, const char* what) {
  namespace net = boost::asio;
  if (ec == net::error::operation_aborted || ec == boost::beast::websocket::error::closed ||
      ec == net::error::eof || ec == boost::beast::http::error::end_of_stream || ec == net::error::connection_reset ||
      ec == net::error::broken_pipe || ec == boost::beast::error::timeout || ec == net::error::not_connected)
    return;
  log.warn("net what={} error=\"{}\"", what, ec.message());
}

}  // namespace pealab::http
