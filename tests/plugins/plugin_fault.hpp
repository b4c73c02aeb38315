// What the contract tests share: the non-finite numbers, and what a call throws as a PluginFault.
#pragma once

#include <gtest/gtest.h>
#include <calfree/types.hpp>

#include <limits>
#include <string>

namespace calfree::test {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kInf = std::numeric_limits<double>::infinity();

// The what() of the PluginFault `call` throws, its kind checked against `kind`; "" when it
// throws none.
template <typename Call>
std::string plugin_fault(PluginKind kind, Call&& call) {
  try {
    call();
  } catch (const PluginFault& e) {
    EXPECT_EQ(e.kind(), kind) << e.what();
    EXPECT_EQ(std::string(e.what()), std::string(to_string(kind)) + " plugin " + e.problem());
    return e.what();
  }
  return "";
}

}  // namespace calfree::test
