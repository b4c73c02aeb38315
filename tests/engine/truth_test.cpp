// Ground truth over HTTP (engine/include/calfree/engine/truth.hpp) against a real loopback
// server: what the twin's /truth answers, garbage, and nobody answering.
#include <calfree/engine/setup.hpp>
#include <calfree/engine/truth.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <httplib.h>

#include <chrono>
#include <string>
#include <thread>

namespace calfree::engine {
namespace {

using ::testing::HasSubstr;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

// A loopback server answering GET /truth with `body` (HTTP `status`).
class TruthServer {
 public:
  TruthServer(std::string body, int status = 200) : body_(std::move(body)), status_(status) {
    server_.Get("/truth", [this](const httplib::Request&, httplib::Response& res) {
      res.status = status_;
      res.set_content(body_, "application/json");
    });
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    while (!server_.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ~TruthServer() {
    server_.stop();
    thread_.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/truth"; }

 private:
  std::string body_;
  int status_;
  httplib::Server server_;
  int port_ = 0;
  std::thread thread_;
};

TEST(HttpTruth, ReadsTheTwinsJson) {
  TruthServer server(R"({"time_s": 2.5, "tip_mm": [450, 0, 600], "target_mm": [750, 0, 200]})");
  const auto truth = make_http_truth(server.url(), 1.0);
  EXPECT_EQ(truth->source(), server.url());
  const TruthSample t = truth->read();
  EXPECT_DOUBLE_EQ(t.time_s, 2.5);
  EXPECT_TRUE(t.tip_mm.isApprox(Vec3(450, 0, 600)));
  EXPECT_TRUE(t.target_mm.isApprox(Vec3(750, 0, 200)));
  EXPECT_DOUBLE_EQ(t.error_mm(), 500.0);
  EXPECT_DOUBLE_EQ(truth->read().error_mm(), 500.0);  // again, on the same connection
}

TEST(HttpTruth, AnswerThatIsNotTheJsonIsABackendErrorNamingTheUrl) {
  for (const std::string body : {"not json", R"({"time_s": 1})",
                                 R"({"time_s": 1, "tip_mm": [1, 2], "target_mm": [1, 2, 3]})"}) {
    TruthServer server(body);
    const auto truth = make_http_truth(server.url(), 1.0);
    EXPECT_THROW(truth->read(), BackendError) << body;
    EXPECT_THAT(error_of([&] { truth->read(); }),
                HasSubstr("truth: GET " + server.url() + ": expected {time_s, tip_mm"))
        << body;
  }
  TruthServer refused("the ground truth is served to loopback clients only", 403);
  EXPECT_THAT(error_of([&] { make_http_truth(refused.url(), 1.0)->read(); }),
              HasSubstr("HTTP 403 the ground truth is served to loopback clients only"));
}

TEST(HttpTruth, NobodyListeningIsABackendError) {
  std::string url;
  {
    TruthServer gone("{}");
    url = gone.url();
  }  // the port is free again
  const auto truth = make_http_truth(url, 0.5);
  EXPECT_THROW(truth->read(), BackendError);
  EXPECT_THAT(error_of([&] { truth->read(); }),
              HasSubstr("truth: GET " + url + ": cannot connect"));
}

TEST(HttpTruth, UrlThatIsNotHttpIsAConfigErrorAtLoad) {
  for (const std::string url : {"ftp://127.0.0.1/truth", "http://", "http://127.0.0.1:99999/truth",
                                "http://127.0.0.1:x/truth"})
    EXPECT_THAT(error_of([&] { Setup::load("", {"truth.url=" + url}); }), HasSubstr("truth.url: "))
        << url;
  EXPECT_NO_THROW(check_truth_url("http://localhost/truth"));
  EXPECT_NO_THROW(Setup::load("", {"truth.url=http://127.0.0.1:8090/truth"}));
}

}  // namespace
}  // namespace calfree::engine
