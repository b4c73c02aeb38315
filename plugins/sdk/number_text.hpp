// Inside the SDK library (not installed): numbers as messages print them.
#pragma once

#include <calfree/types.hpp>

#include <string>

namespace calfree::sdk {

// `v` with up to 15 significant digits and no trailing zeros: 1000000, 0.05, nan, -inf.
std::string number_text(double v);
// "(x, y)" and "(x, y, z)" of number_text.
std::string vector_text(const Vec2& v);
std::string vector_text(const Vec3& v);

}  // namespace calfree::sdk
