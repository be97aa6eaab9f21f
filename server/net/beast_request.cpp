#include "net/beast_request.h"

namespace semap::net {

HttpRequest toHttpRequest(const boost::beast::http::request_header<>& header) {
  HttpRequest request;
  request.method = std::string(header.method_string());
  request.target = std::string(header.target());
  for (const auto& field : header)
    request.headers.emplace(std::string(field.name_string()), std::string(field.value()));
  return request;
}

}  // namespace semap::net
