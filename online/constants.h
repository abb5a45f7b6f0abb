// almmpc — mathematical constants (M_PI is not standard C++ and is missing on some toolchains).
#pragma once

namespace almmpc {

inline constexpr double kPi = 3.14159265358979323846;

}  // namespace almmpc
