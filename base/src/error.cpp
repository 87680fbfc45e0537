#include "hybridlearn/base/error.hpp"

#include <sstream>

namespace hybridlearn {

std::string number_text(double v, int digits) {
  std::ostringstream o;
  o.precision(digits);
  o << v;
  return o.str();
}

}  // namespace hybridlearn
