#include "net/http_types.h"

#include <algorithm>
#include <cctype>
#include <nlohmann/json.hpp>

namespace semap::net {

bool CaseInsensitiveLess::operator()(std::string_view a, std::string_view b) const {
  return std::lexicographical_compare(a.begin(), a.end(), b.begin(), b.end(), [](char x, char y) {
    return std::tolower(static_cast<unsigned char>(x)) <
           std::tolower(static_cast<unsigned char>(y));
  });
}

std::optional<std::string_view> HttpRequest::header(std::string_view name) const {
  const auto it = headers.find(name);
  if (it == headers.end()) return std::nullopt;
  return std::string_view(it->second);
}

HttpReply HttpReply::json(int status, const nlohmann::json& value) {
  HttpReply reply;
  reply.status = status;
  // Replies echo parts of requests (a header, a name); bytes that are not UTF-8 become
  // U+FFFD rather than an exception.
  reply.body = value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  return reply;
}

HttpReply HttpReply::error(int status, std::string_view code, std::string_view message) {
  return json(status, {{"error", {{"code", code}, {"message", message}}}});
}

}  // namespace semap::net
