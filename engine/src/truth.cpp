#include <calfree/engine/truth.hpp>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <cmath>

namespace calfree::engine {
namespace {

struct Url {
  std::string host;
  int port = 80;
  std::string path = "/truth";
};

Url parse_url(const std::string& url) {
  const std::string scheme = "http://";
  auto bad = [&](const std::string& why) {
    return ConfigError("truth.url: " + why + ", e.g. http://127.0.0.1:8090/truth; got '" + url +
                       "'");
  };
  if (url.rfind(scheme, 0) != 0) throw bad("expected an http:// URL");
  Url u;
  std::string rest = url.substr(scheme.size());
  if (const auto slash = rest.find('/'); slash != std::string::npos) {
    u.path = rest.substr(slash);
    rest.resize(slash);
  }
  if (const auto colon = rest.rfind(':'); colon != std::string::npos) {
    const std::string port = rest.substr(colon + 1);
    if (port.empty() || port.size() > 5 ||
        port.find_first_not_of("0123456789") != std::string::npos || std::stoi(port) < 1 ||
        std::stoi(port) > 65535)
      throw bad("the port must be 1..65535");
    u.port = std::stoi(port);
    rest.resize(colon);
  }
  if (rest.empty()) throw bad("no host");
  u.host = rest;
  return u;
}

Vec3 vec3_of(const nlohmann::json& j, const char* key) {
  const auto& v = j.at(key);
  if (!v.is_array() || v.size() != 3)
    throw std::runtime_error(std::string(key) + " is not [x, y, z]");
  Vec3 out(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
  if (!out.allFinite()) throw std::runtime_error(std::string(key) + " is not finite");
  return out;
}

class HttpTruth final : public GroundTruth {
 public:
  HttpTruth(const std::string& url, double timeout_s) : url_(url), u_(parse_url(url)) {
    client_ = std::make_unique<httplib::Client>(u_.host, u_.port);
    const auto us = static_cast<long>(std::llround(timeout_s * 1e6));
    client_->set_connection_timeout(us / 1000000, us % 1000000);
    client_->set_read_timeout(us / 1000000, us % 1000000);
    client_->set_keep_alive(true);   // one connection for the whole run
    client_->set_tcp_nodelay(true);  // without: 40 ms per answer (Nagle against delayed ACK)
  }

  TruthSample read() override {
    const auto res = client_->Get(u_.path);
    if (!res) {
      const httplib::Error e = res.error();
      throw BackendError("truth: GET " + url_ + ": " +
                         (e == httplib::Error::Connection ? std::string("cannot connect")
                          : e == httplib::Error::Read ? std::string("no answer within timeout_s")
                                                      : "failed (" + httplib::to_string(e) + ")"));
    }
    if (res->status != 200)
      throw BackendError("truth: GET " + url_ + ": HTTP " + std::to_string(res->status) + " " +
                         res->body.substr(0, 80));
    try {
      const auto j = nlohmann::json::parse(res->body);
      TruthSample t;
      t.time_s = j.at("time_s").get<double>();
      t.tip_mm = vec3_of(j, "tip_mm");
      t.target_mm = vec3_of(j, "target_mm");
      return t;
    } catch (const std::exception& e) {
      throw BackendError(
          "truth: GET " + url_ +
          ": expected {time_s, tip_mm: [x, y, z], target_mm: [x, y, z]}: " + e.what());
    }
  }

  std::string source() const override { return url_; }

 private:
  std::string url_;
  Url u_;
  std::unique_ptr<httplib::Client> client_;
};

}  // namespace

void check_truth_url(const std::string& url) { parse_url(url); }

std::unique_ptr<GroundTruth> make_http_truth(const std::string& url, double timeout_s) {
  return std::make_unique<HttpTruth>(url, timeout_s);
}

}  // namespace calfree::engine
