#include "plant/bouc_wen_hysteresis.hpp"

#include <cmath>

namespace pealab {

BoucWenHysteresis::BoucWenHysteresis(double A, double B, double G, double dp) noexcept
    : Ad_(A * dp), B_(B), G_(G), k_o_(B - G), k_s_(B + G), winf_o_(Ad_ / k_o_), winf_s_(Ad_ / k_s_) {}

}  // namespace pealab
