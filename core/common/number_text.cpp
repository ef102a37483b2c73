#include "common/number_text.hpp"

#include <sstream>

namespace pealab {

std::string num(double v, int precision) {
  std::ostringstream os;
  os.precision(precision);
  os << v;
  return os.str();
}

}  // namespace pealab
