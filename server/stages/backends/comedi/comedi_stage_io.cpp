#include "stages/backends/comedi/comedi_stage_io.hpp"

#include <comedilib.h>
#include <time.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "realtime/monotonic_clock.hpp"

namespace pealab::stages::comedi {

namespace {

unsigned parse_aref(const std::string& s) {
  if (s == "ground") return AREF_GROUND;
  if (s == "common") return AREF_COMMON;
  if (s == "diff") return AREF_DIFF;
  if (s == "other") return AREF_OTHER;
  throw std::invalid_argument("comedi.ai_aref: '" + s + "' is not one of ground, common, diff, other");
}

// One channel's conversion: a polynomial both ways (the board's calibration, or the linear
// range written as a first-order polynomial), the range's ends and maxdata.
struct Channel {
  unsigned subdevice = 0, channel = 0, range = 0;
  lsampl_t maxdata = 0;
  double v_min = 0.0, v_max = 0.0;
  comedi_polynomial_t to_phys{}, from_phys{};
  const char* how = "linear";

  // u clamped to the range, then the calibrated code, clamped to [0, maxdata] (comedi_from_physical
  // only rounds: an out-of-range voltage would wrap the unsigned code).
  lsampl_t code(double v) const noexcept {
    if (!(v >= v_min)) v = v_min;  // also NaN
    if (v > v_max) v = v_max;
    double c = 0.0;
    {
      // The polynomial's value before rounding, to clamp it: the same sum comedilib evaluates.
      const double x = v - from_phys.expansion_origin;
      double term = 1.0;
      for (unsigned i = 0; i <= from_phys.order && i < COMEDI_MAX_NUM_POLYNOMIAL_COEFFICIENTS; ++i) {
        c += from_phys.coefficients[i] * term;
        term *= x;
      }
    }
    if (!(c >= 0.0)) return 0;
    if (c >= static_cast<double>(maxdata)) return maxdata;
    return comedi_from_physical(v, &from_phys);
  }
  double volts(lsampl_t c) const noexcept { return comedi_to_physical(c, &to_phys); }
};

}  // namespace

struct ComediStageIo::Impl {
  comedi_t* dev = nullptr;
  Channel ao, ai;
};

ComediStageIo::ComediStageIo(ComediSettings settings, Calibration calibration)
    : settings_(std::move(settings)), calibration_(calibration), aref_(parse_aref(settings_.ai_aref)) {
  if (!std::isfinite(calibration_.um_per_v) || !std::isfinite(calibration_.offset_um))
    throw std::invalid_argument("comedi calibration: um_per_v and offset_um must be finite");
  if (settings_.device.empty()) throw std::invalid_argument("comedi.device: empty (e.g. /dev/comedi0)");
}

ComediStageIo::~ComediStageIo() { close(); }

void ComediStageIo::open() {
  if (impl_) return;
  const std::string& dev_name = settings_.device;
  errno = 0;
  comedi_t* dev = comedi_open(dev_name.c_str());
  if (dev == nullptr) {
    const int err = errno;
    throw std::runtime_error("comedi: cannot open " + dev_name + ": " +
                             (err != 0 ? std::strerror(err) : comedi_strerror(comedi_errno())));
  }
  auto impl = std::make_unique<Impl>();
  impl->dev = dev;
  auto fail = [&](const std::string& why) {
    comedi_close(dev);
    return std::runtime_error("comedi " + dev_name + ": " + why);
  };
  auto setup = [&](Channel& ch, int subdevice, int channel, int range, int type, const char* kind,
                   const char* field, comedi_conversion_direction) {
    int sub = subdevice;
    if (sub < 0) {
      sub = comedi_find_subdevice_by_type(dev, type, 0);
      if (sub < 0) throw fail(std::string("no ") + kind + " subdevice on this board");
    } else if (comedi_get_subdevice_type(dev, static_cast<unsigned>(sub)) != type) {
      throw fail(std::string("comedi.") + field + "_subdevice " + std::to_string(sub) + " is not an " + kind +
                 " subdevice");
    }
    const auto s = static_cast<unsigned>(sub);
    const int n_ch = comedi_get_n_channels(dev, s);
    if (channel < 0 || channel >= n_ch)
      throw fail(std::string("comedi.") + field + "_channel " + std::to_string(channel) + " out of range (0.." +
                 std::to_string(n_ch - 1) + ")");
    const auto c = static_cast<unsigned>(channel);
    const int n_r = comedi_get_n_ranges(dev, s, c);
    if (range < 0 || range >= n_r)
      throw fail(std::string("comedi.") + field + "_range " + std::to_string(range) + " out of range (0.." +
                 std::to_string(n_r - 1) + ")");
    const auto r = static_cast<unsigned>(range);
    ch.subdevice = s;
    ch.channel = c;
    ch.range = r;
    ch.maxdata = comedi_get_maxdata(dev, s, c);
    const comedi_range* rng = comedi_get_range(dev, s, c, r);
    if (rng == nullptr || ch.maxdata == 0) throw fail(std::string("cannot read the ") + kind + " range");
    ch.v_min = rng->min;
    ch.v_max = rng->max;
    // The board's calibration: a software calibration file where the subdevice needs one,
    // else the driver's hardware calibration; the linear range when neither is there.
    bool have = false;
    if (comedi_get_subdevice_flags(dev, s) & SDF_SOFT_CALIBRATED) {
      if (char* path = comedi_get_default_calibration_path(dev)) {
        if (comedi_calibration_t* cal = comedi_parse_calibration_file(path)) {
          have = comedi_get_softcal_converter(s, c, r, COMEDI_TO_PHYSICAL, cal, &ch.to_phys) == 0 &&
                 comedi_get_softcal_converter(s, c, r, COMEDI_FROM_PHYSICAL, cal, &ch.from_phys) == 0;
          comedi_cleanup_calibration(cal);
        }
        std::free(path);
      }
      if (have) ch.how = "softcal";
    } else {
      have = comedi_get_hardcal_converter(dev, s, c, r, COMEDI_TO_PHYSICAL, &ch.to_phys) == 0 &&
             comedi_get_hardcal_converter(dev, s, c, r, COMEDI_FROM_PHYSICAL, &ch.from_phys) == 0;
      if (have) ch.how = "hardcal";
    }
    if (!have) {  // v = v_min + c (v_max - v_min)/maxdata, and its inverse
      const double span = ch.v_max - ch.v_min, md = static_cast<double>(ch.maxdata);
      ch.to_phys = {};
      ch.to_phys.coefficients[0] = ch.v_min;
      ch.to_phys.coefficients[1] = span / md;
      ch.to_phys.order = 1;
      ch.from_phys = {};
      ch.from_phys.coefficients[1] = md / span;
      ch.from_phys.expansion_origin = ch.v_min;
      ch.from_phys.order = 1;
      ch.how = "linear";
    }
  };
  comedi_set_global_oor_behavior(COMEDI_OOR_NUMBER);
  setup(impl->ao, settings_.ao_subdevice, settings_.ao_channel, settings_.ao_range, COMEDI_SUBD_AO, "analog output",
        "ao", COMEDI_FROM_PHYSICAL);
  setup(impl->ai, settings_.ai_subdevice, settings_.ai_channel, settings_.ai_range, COMEDI_SUBD_AI, "analog input",
        "ai", COMEDI_TO_PHYSICAL);
  impl_ = std::move(impl);
}

void ComediStageIo::begin(std::uint64_t, double u_hold, double) {
  if (!impl_) throw std::runtime_error("comedi " + settings_.device + ": begin() before open()");
  sent_ = received_ = lost_ = 0;
  const Channel& ao = impl_->ao;
  if (comedi_data_write(impl_->dev, ao.subdevice, ao.channel, ao.range, AREF_GROUND, ao.code(u_hold)) < 0)
    throw std::runtime_error("comedi " + settings_.device + ": cannot write the hold voltage: " +
                             comedi_strerror(comedi_errno()));
}

IoSample ComediStageIo::sample(unsigned data, std::int64_t round_trip_ns) const noexcept {
  const Channel& ai = impl_->ai;
  IoSample s;
  s.ok = true;
  s.x_um = calibration_.offset_um + calibration_.um_per_v * ai.volts(data);
  s.round_trip_ns = round_trip_ns;
  s.at_rail = data == 0 || data >= ai.maxdata;  // clipped by the board's range, not measured
  return s;
}

IoSample ComediStageIo::read(std::int64_t, std::int64_t) noexcept {
  IoSample s;
  if (!impl_) {
    lost_.fetch_add(1, std::memory_order_relaxed);
    return s;
  }
  const Channel& ai = impl_->ai;
  lsampl_t data = 0;
  const std::int64_t t0 = realtime::monotonic_ns();
  const int rc = comedi_data_read(impl_->dev, ai.subdevice, ai.channel, ai.range, aref_, &data);
  const std::int64_t t1 = realtime::monotonic_ns();
  if (rc < 0) {
    lost_.fetch_add(1, std::memory_order_relaxed);
    return s;
  }
  received_.fetch_add(1, std::memory_order_relaxed);
  return sample(data, t1 - t0);
}

double ComediStageIo::write(std::int64_t, double u_v) noexcept {
  if (!impl_) return dac(u_v);
  const Channel& ao = impl_->ao;
  const lsampl_t code = ao.code(u_v);
  (void)comedi_data_write(impl_->dev, ao.subdevice, ao.channel, ao.range, AREF_GROUND, code);
  sent_.fetch_add(1, std::memory_order_relaxed);
  return ao.volts(code);
}

double ComediStageIo::dac(double u_v) const noexcept {
  if (!impl_) return std::nan("");
  return impl_->ao.volts(impl_->ao.code(u_v));
}

double ComediStageIo::dac_within(double u_v, double lo, double hi) const noexcept {
  if (!impl_) return std::numeric_limits<double>::quiet_NaN();
  const Channel& ao = impl_->ao;
  lsampl_t c = ao.code(u_v);
  // Codes rise with volts on every range comedilib knows; step toward the inside.
  while (c > 0 && ao.volts(c) > hi) --c;
  while (c < ao.maxdata && ao.volts(c) < lo) ++c;
  const double v = ao.volts(c);
  return v >= lo && v <= hi ? v : std::numeric_limits<double>::quiet_NaN();
}

std::optional<IoSample> ComediStageIo::hold_safe(double u_v, double) noexcept {
  if (!impl_) return std::nullopt;
  const Channel& ao = impl_->ao;
  if (comedi_data_write(impl_->dev, ao.subdevice, ao.channel, ao.range, AREF_GROUND, ao.code(u_v)) < 0)
    return std::nullopt;
  const Channel& ai = impl_->ai;
  lsampl_t data = 0;
  const std::int64_t t0 = realtime::monotonic_ns();
  if (comedi_data_read(impl_->dev, ai.subdevice, ai.channel, ai.range, aref_, &data) < 0) return std::nullopt;
  return sample(data, realtime::monotonic_ns() - t0);
}

IoCounters ComediStageIo::counters() const noexcept {
  IoCounters c;
  c.sent = sent_.load(std::memory_order_relaxed);
  c.received = received_.load(std::memory_order_relaxed);
  c.lost = lost_.load(std::memory_order_relaxed);
  return c;
}

void ComediStageIo::close() noexcept {
  if (!impl_) return;
  comedi_close(impl_->dev);
  impl_.reset();
}

std::string ComediStageIo::conversion() const {
  if (!impl_) return "closed";
  return std::string(impl_->ao.how) + " / " + impl_->ai.how;
}

}  // namespace pealab::stages::comedi
