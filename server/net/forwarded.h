// The client behind a reverse proxy. Behind nginx every connection comes from the proxy, so
// per-client limits and logs would see one client; a proxy that the operator trusts
// (`semap serve --trusted-proxy CIDR`) says who its client is in `Forwarded` (RFC 7239,
// `for=`) or `X-Forwarded-For`. Each hop appends the address it saw, so the list is read from
// the right: the first address that is not itself a trusted proxy is the client. Entries
// left of it may be forged by the client and are never used; a peer that is not trusted
// has its forwarding headers ignored.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace semap::net {

class TrustedProxies {
 public:
  TrustedProxies() = default;
  // IPv4 or IPv6 networks ("10.0.0.0/8", "::1/128"); an address alone is its own network.
  // Throws std::invalid_argument naming the entry that is not one.
  explicit TrustedProxies(const std::vector<std::string>& networks);

  bool empty() const { return networks_.empty(); }
  bool contains(std::string_view address) const;

  // The client's address for a request from `peer` with these header values (nullopt: not
  // sent). `Forwarded` is read when present, else `X-Forwarded-For`. The peer itself when it
  // is not trusted, sends neither header, or the nearest hop is not an address.
  std::string clientOf(std::string_view peer, std::optional<std::string_view> forwarded,
                       std::optional<std::string_view> x_forwarded_for) const;

 private:
  struct Network {
    std::vector<unsigned char> prefix;  // the network's address bytes (4 or 16)
    int bits = 0;
  };
  std::vector<Network> networks_;
};

// The `for=` addresses of a Forwarded header, in order, without ports, brackets or quotes
// ("" for an element without one, or with an obfuscated or "unknown" node).
std::vector<std::string> forwardedFor(std::string_view header);

}  // namespace semap::net
