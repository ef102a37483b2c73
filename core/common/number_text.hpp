#pragma once
// How a number is written in a message (errors, warnings): the shortest form with `precision`
// significant digits ("0.0002", "1e+05"), the same wherever a message is made.
#include <string>

namespace pealab {

std::string num(double v, int precision = 10);

}  // namespace pealab
