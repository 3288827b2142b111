#pragma once
// Alignment before engagement, so that engaging (or re-engaging after a fault) never makes the
// slave jump to wherever the master happens to be.
//
// Slave side, Aligner: a reference r that starts at the slave's measured position and moves to the
// remote (master) position m at a bounded speed, per axis i and cycle k:
//     r_i[k+1] = r_i[k] + clamp(m_i[k] − r_i[k], −v_max,i·dt, +v_max,i·dt)        (rate limiter)
// so |r_i[k+1] − r_i[k]| <= v_max,i·dt always. The slave tracks r (SafeHold::track() or its own
// position loop). aligned() once |m_i − r_i| <= tol_i and |x_i − m_i| <= tol_i on every axis for
// settle_s, x the measured position: then the controller takes over with an error of at most tol.
// A master that moves faster than v_max is never caught: the node stays aligning (by design).
//
// Master side, Reanchor: instead of moving the slave, shift the master's frame. anchor() stores
//     o = x_slave − x_master
// and the master sends x_master + o (to_remote) and reads the slave's position as x_slave − o
// (from_remote), so at the anchor instant the two poses coincide and nothing moves. With
// re-anchoring the slave's Aligner sees m == x and reports aligned right away.
//
// Non-finite inputs or dt <= 0 never move the reference. No allocation, no exceptions after
// construction.
#include "teleop/core/types.hpp"

namespace teleop::safety {

struct AlignerParams {
  core::Vec3 max_speed = core::Vec3::Constant(0.05);   ///< per axis, position units/s, > 0
  core::Vec3 tolerance = core::Vec3::Constant(1e-3);   ///< per axis, position units, > 0
  double settle_s = 0.0;                               ///< time to stay within tolerance, >= 0
};

class Aligner {
 public:
  /// Keys: "max_speed", "tolerance", "settle_s".
  explicit Aligner(const AlignerParams& p = {});

  /// Forget the previous alignment; the next step() starts the reference at the measured position.
  void reset() noexcept;
  /// Start explicitly at `from` (e.g. the held position on entering aligning).
  void start(const core::Vec3& from) noexcept;

  /// One cycle: `measured` = local position, `target` = remote position. Returns the reference.
  const core::Vec3& step(const core::Vec3& measured, const core::Vec3& target, double dt_s) noexcept;

  const core::Vec3& reference() const noexcept { return ref_; }
  bool started() const noexcept { return started_; }
  bool aligned() const noexcept { return aligned_; }
  /// Time spent aligning since reset()/start() (sum of the dt of the steps).
  double elapsed_s() const noexcept { return elapsed_s_; }
  const AlignerParams& params() const noexcept { return p_; }

  /// |a_i − b_i| <= tol_i on every axis (false if anything is non-finite).
  static bool within(const core::Vec3& a, const core::Vec3& b, const core::Vec3& tol) noexcept;

 private:
  AlignerParams p_;
  core::Vec3 ref_ = core::Vec3::Zero();
  bool started_ = false;
  bool aligned_ = false;
  double in_tol_s_ = 0.0;
  double elapsed_s_ = 0.0;
};

/// Master-side re-anchoring: a constant offset between the master's frame and the slave's.
class Reanchor {
 public:
  /// o = slave − master; ignored (returns false) if either is non-finite.
  bool anchor(const core::Vec3& master, const core::Vec3& slave) noexcept;
  void clear() noexcept;
  bool anchored() const noexcept { return anchored_; }
  const core::Vec3& offset() const noexcept { return offset_; }
  /// The master position expressed in the slave's frame (what the master sends): master + o.
  core::Vec3 to_remote(const core::Vec3& master) const noexcept { return master + offset_; }
  /// The slave position expressed in the master's frame: slave − o.
  core::Vec3 from_remote(const core::Vec3& slave) const noexcept { return slave - offset_; }

 private:
  core::Vec3 offset_ = core::Vec3::Zero();
  bool anchored_ = false;
};

}  // namespace teleop::safety
