#include "net/forwarded.h"

#include <boost/asio/ip/address.hpp>
#include <cctype>
#include <stdexcept>

namespace semap::net {
namespace {

namespace ip = boost::asio::ip;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split(std::string_view s, char separator) {
  std::vector<std::string_view> parts;
  size_t begin = 0;
  for (size_t i = 0; i <= s.size(); ++i)
    if (i == s.size() || s[i] == separator) {
      parts.push_back(trim(s.substr(begin, i - begin)));
      begin = i + 1;
    }
  return parts;
}

// The address's bytes (an IPv4-mapped IPv6 address as IPv4), or nullopt.
std::optional<std::vector<unsigned char>> addressBytes(std::string_view text) {
  boost::system::error_code ec;
  ip::address a = ip::make_address(std::string(text), ec);
  if (ec) return std::nullopt;
  if (a.is_v6() && a.to_v6().is_v4_mapped()) a = ip::make_address_v4(ip::v4_mapped, a.to_v6());
  if (a.is_v4()) {
    const auto b = a.to_v4().to_bytes();
    return std::vector<unsigned char>(b.begin(), b.end());
  }
  const auto b = a.to_v6().to_bytes();
  return std::vector<unsigned char>(b.begin(), b.end());
}

// An X-Forwarded-For or Forwarded node without its port: "1.2.3.4:80" -> "1.2.3.4",
// "[::1]:80" -> "::1"; a bare IPv6 address stays whole.
std::string withoutPort(std::string_view node) {
  if (!node.empty() && node.front() == '[') {
    const size_t close = node.find(']');
    return std::string(close == std::string_view::npos ? node.substr(1)
                                                       : node.substr(1, close - 1));
  }
  const size_t colon = node.find(':');
  if (colon != std::string_view::npos && node.find(':', colon + 1) == std::string_view::npos)
    return std::string(node.substr(0, colon));
  return std::string(node);
}

// A hop of either header as an address without its port, or "" when it is not one.
std::string hopAddress(std::string_view node) {
  std::string address = withoutPort(node);
  return addressBytes(address) ? address : "";
}

}  // namespace

TrustedProxies::TrustedProxies(const std::vector<std::string>& networks) {
  for (const std::string& entry : networks) {
    const size_t slash = entry.find('/');
    const auto bytes = addressBytes(entry.substr(0, slash));
    if (!bytes)
      throw std::invalid_argument("trusted proxy '" + entry + "' is not an address or network");
    const int max_bits = static_cast<int>(bytes->size()) * 8;
    int bits = max_bits;
    if (slash != std::string::npos) {
      const std::string length = entry.substr(slash + 1);
      size_t used = 0;
      try {
        bits = std::stoi(length, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (length.empty() || used != length.size() || bits < 0 || bits > max_bits)
        throw std::invalid_argument("trusted proxy '" + entry + "': the prefix length must be 0-" +
                                    std::to_string(max_bits));
    }
    networks_.push_back({*bytes, bits});
  }
}

bool TrustedProxies::contains(std::string_view address) const {
  const auto bytes = addressBytes(address);
  if (!bytes) return false;
  for (const Network& n : networks_) {
    if (n.prefix.size() != bytes->size()) continue;
    bool inside = true;
    for (int bit = 0; bit < n.bits && inside; ++bit) {
      const unsigned mask = 0x80u >> (bit % 8);
      inside = ((n.prefix[bit / 8] ^ (*bytes)[bit / 8]) & mask) == 0;
    }
    if (inside) return true;
  }
  return false;
}

std::vector<std::string> forwardedFor(std::string_view header) {
  std::vector<std::string> out;
  for (std::string_view element : split(header, ',')) {
    std::string address;
    for (std::string_view pair : split(element, ';')) {
      const size_t equals = pair.find('=');
      if (equals == std::string_view::npos) continue;
      std::string name(trim(pair.substr(0, equals)));
      for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      if (name != "for") continue;
      std::string_view value = trim(pair.substr(equals + 1));
      if (value.size() >= 2 && value.front() == '"' && value.back() == '"')
        value = value.substr(1, value.size() - 2);
      address = hopAddress(value);
    }
    out.push_back(address);
  }
  return out;
}

std::string TrustedProxies::clientOf(std::string_view peer,
                                     std::optional<std::string_view> forwarded,
                                     std::optional<std::string_view> x_forwarded_for) const {
  if (!contains(peer) || (!forwarded && !x_forwarded_for)) return std::string(peer);
  std::vector<std::string> hops;
  if (forwarded) {
    hops = forwardedFor(*forwarded);
  } else {
    for (std::string_view node : split(*x_forwarded_for, ',')) hops.push_back(hopAddress(node));
  }
  std::string client(peer);
  for (auto hop = hops.rbegin(); hop != hops.rend(); ++hop) {
    if (hop->empty()) break;  // not an address: what lies left of it cannot be checked
    client = *hop;
    if (!contains(client)) break;
  }
  return client;
}

}  // namespace semap::net
