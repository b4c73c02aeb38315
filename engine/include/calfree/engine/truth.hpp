// Ground truth over HTTP (section `truth`, docs/config.md): `calfree twin` serves its
// simulation's tip and ball at GET /truth, on loopback only, as
//   {"time_s": 12.34, "tip_mm": [x, y, z], "target_mm": [x, y, z]}
// and any other source of truth (a motion-capture bridge) may answer the same JSON.
#pragma once

#include <calfree/truth.hpp>

#include <memory>
#include <string>

namespace calfree::engine {

// Throws ConfigError unless `url` is http://HOST:PORT/PATH (PORT and PATH optional: 80, /truth).
void check_truth_url(const std::string& url);

// A GroundTruth reading `url`; each read() waits at most `timeout_s` and throws BackendError
// naming the URL when the answer does not come or is not the JSON above.
std::unique_ptr<GroundTruth> make_http_truth(const std::string& url, double timeout_s);

}  // namespace calfree::engine
