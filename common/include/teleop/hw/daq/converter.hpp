#pragma once
// Raw code <-> physical value of one DAQ channel in one range, through libcomedi's own conversions:
//   linear (no calibration):  phys = min + (max − min)·raw / maxdata            (comedi_to_phys)
//                             raw  = round((phys − min)/(max − min)·maxdata), clamped to [0, maxdata]
//                                                                              (comedi_from_phys)
//   calibrated (a board's calibration file, polynomial about an expansion origin x0):
//                             phys = Σ_k c_k (raw − x0)^k,  raw = round(Σ_k d_k (phys − y0)^k)
//                                                             (comedi_to_physical / comedi_from_physical)
// The quantization step is the physical change of one code, (max − min)/maxdata for the linear map;
// quantize(v) is the value the channel would actually output or read for v.
// A raw code at either end (0 or maxdata) is a saturated reading: saturated() says so.
#include <array>
#include <cstdint>
#include <string>

namespace teleop::hw::daq {

enum class Unit { Volt, MilliAmpere, None };
std::string to_string(Unit u);

struct Range {
  double min = 0.0;
  double max = 0.0;
  Unit unit = Unit::Volt;
};
std::string to_string(const Range& r);  ///< "[-10, 10] V"

/// A calibration polynomial (comedi_polynomial_t): Σ_{k ≤ order} coefficients[k]·(x − expansion_origin)^k.
struct Polynomial {
  std::array<double, 4> coefficients{};
  double expansion_origin = 0.0;
  unsigned order = 0;
};

class Converter {
 public:
  /// Linear map of `range` over 0..maxdata. Throws ParamError("range") when max <= min or maxdata == 0.
  Converter(const Range& range, std::uint32_t maxdata);
  /// Calibrated: to_phys / from_phys polynomials from the board's calibration, range for limits.
  Converter(const Range& range, std::uint32_t maxdata, const Polynomial& to_phys, const Polynomial& from_phys);

  double to_phys(std::uint32_t raw) const;
  /// Clamped to 0..maxdata; a non-finite value maps to the code nearest 0 in physical terms.
  std::uint32_t from_phys(double phys) const;
  double quantize(double phys) const { return to_phys(from_phys(phys)); }
  /// Physical change per code: (max − min)/maxdata.
  double step() const { return (range_.max - range_.min) / static_cast<double>(maxdata_); }
  bool saturated(std::uint32_t raw) const { return raw == 0 || raw >= maxdata_; }
  bool in_range(double phys) const { return phys >= range_.min && phys <= range_.max; }
  bool calibrated() const { return calibrated_; }
  const Range& range() const { return range_; }
  std::uint32_t maxdata() const { return maxdata_; }

 private:
  Range range_;
  std::uint32_t maxdata_;
  bool calibrated_ = false;
  Polynomial to_phys_{}, from_phys_{};
};

}  // namespace teleop::hw::daq
