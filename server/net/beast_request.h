// A Beast request header as the server's own HttpRequest (net/http_types.h): what the
// connection hands the router, and what the router fuzzer builds from raw bytes.
#pragma once

#include <boost/beast/http/message.hpp>

#include "net/http_types.h"

namespace semap::net {

// Method, target (still encoded) and every field; of repeated fields the first is kept.
HttpRequest toHttpRequest(const boost::beast::http::request_header<>& header);

}  // namespace semap::net
