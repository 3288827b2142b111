#include "teleop/hw/daq/converter.hpp"

#include "teleop/core/error.hpp"

#include <comedilib.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace teleop::hw::daq {

namespace {
comedi_range to_comedi(const Range& r) {
  comedi_range c{};
  c.min = r.min;
  c.max = r.max;
  c.unit = r.unit == Unit::Volt ? UNIT_volt : r.unit == Unit::MilliAmpere ? UNIT_mA : UNIT_none;
  return c;
}
comedi_polynomial_t to_comedi(const Polynomial& p) {
  comedi_polynomial_t c{};
  for (std::size_t k = 0; k < p.coefficients.size(); ++k) c.coefficients[k] = p.coefficients[k];
  c.expansion_origin = p.expansion_origin;
  c.order = p.order;
  return c;
}
}  // namespace

std::string to_string(Unit u) {
  switch (u) {
    case Unit::Volt: return "V";
    case Unit::MilliAmpere: return "mA";
    case Unit::None: return "(no unit)";
  }
  return "?";
}

std::string to_string(const Range& r) {
  std::ostringstream os;
  os << '[' << r.min << ", " << r.max << "] " << to_string(r.unit);
  return os.str();
}

Converter::Converter(const Range& range, std::uint32_t maxdata) : range_(range), maxdata_(maxdata) {
  if (!(std::isfinite(range.min) && std::isfinite(range.max) && range.max > range.min)) {
    throw core::ParamError("range", "range " + to_string(range) + " must have min < max");
  }
  if (maxdata == 0) throw core::ParamError("maxdata", "a channel needs maxdata > 0");
}

Converter::Converter(const Range& range, std::uint32_t maxdata, const Polynomial& to_phys,
                     const Polynomial& from_phys)
    : Converter(range, maxdata) {
  if (to_phys.order >= to_phys.coefficients.size() || from_phys.order >= from_phys.coefficients.size()) {
    throw core::ParamError("calibration", "polynomial order must be < 4 (comedilib's limit)");
  }
  calibrated_ = true;
  to_phys_ = to_phys;
  from_phys_ = from_phys;
}

double Converter::to_phys(std::uint32_t raw) const {
  if (calibrated_) {
    const comedi_polynomial_t p = to_comedi(to_phys_);
    return comedi_to_physical(raw, &p);
  }
  comedi_range r = to_comedi(range_);
  const double v = comedi_to_phys(raw, &r, maxdata_);
  // libcomedi's default out-of-range behaviour turns the end codes into NaN; saturated() reports
  // those, the value stays the range's end.
  if (std::isnan(v)) return raw == 0 ? range_.min : range_.max;
  return v;
}

std::uint32_t Converter::from_phys(double phys) const {
  // Clamp in physical terms first: the calibration polynomial is only meant for the range.
  phys = std::isfinite(phys) ? std::clamp(phys, range_.min, range_.max) : std::clamp(0.0, range_.min, range_.max);
  if (calibrated_) {
    const comedi_polynomial_t p = to_comedi(from_phys_);
    const std::uint32_t raw = comedi_from_physical(phys, &p);
    return std::min(raw, maxdata_);
  }
  comedi_range r = to_comedi(range_);
  return comedi_from_phys(phys, &r, maxdata_);
}

}  // namespace teleop::hw::daq
