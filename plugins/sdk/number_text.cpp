#include "number_text.hpp"

#include <sstream>

namespace calfree::sdk {

std::string number_text(double v) {
  std::ostringstream os;
  os.precision(15);
  os << v;
  return os.str();
}

std::string vector_text(const Vec2& v) {
  return "(" + number_text(v.x()) + ", " + number_text(v.y()) + ")";
}

std::string vector_text(const Vec3& v) {
  return "(" + number_text(v.x()) + ", " + number_text(v.y()) + ", " + number_text(v.z()) + ")";
}

}  // namespace calfree::sdk
