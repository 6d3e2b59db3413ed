#include "control/error_model.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "control/so3.hpp"
#include "model/kmath.hpp"

namespace quadbench::error_model {

LinearModel continuous_model(const QuadParams& p) {
  LinearModel c;
  c.A.setZero();
  c.B.setZero();
  for (int i = 0; i < 6; ++i) c.A(i, 6 + i) = 1.0;  // d(pos, att)/dt = (vel, rates)
  c.A(6, 4) = p.g;                                   // ddx = g theta (heading frame)
  c.A(7, 3) = -p.g;                                  // ddy = -g phi
  c.B(8, 0) = 1.0 / p.m;                             // ddz = dU1 / m
  c.B(9, 1) = 1.0 / p.Jxx;
  c.B(10, 2) = 1.0 / p.Jyy;
  c.B(11, 3) = 1.0 / p.Jzz;
  return c;
}

// Why the series terminate. Order the states by levels: pos 0, vel 1, att 2, rates 3. Every
// nonzero entry A(i, j) of the hover model takes a state of level l(j) into the derivative of
// one of a lower level l(i) = l(j) - 1 (pos <- vel, vel <- att through g, att <- rates), so A
// maps the span of the levels <= L into that of the levels <= L - 1, and A^4 maps everything
// to 0: A is nilpotent of index 4 (x: rate -> att -> vel -> pos is a chain of 4). Then
//   exp(A h) = I + A h + A^2 h^2/2 + A^3 h^3/6,
//   int_0^h exp(A s) ds B = (I h + A h^2/2 + A^2 h^3/6 + A^3 h^4/24) B,
// exactly, and in floating point too: the powers' structural zeros are exact zeros, so the
// loop below stops at the power that is exactly 0 (A^4) with no truncation.
LinearModel discretise(const LinearModel& c, double h) {
  if (!(h > 0.0) || !std::isfinite(h)) {
    std::ostringstream msg;
    msg << "discretise: the step h = " << h << " must be positive and finite";
    throw std::invalid_argument(msg.str());
  }
  LinearModel d;
  d.A = StateMatrix::Identity();
  StateMatrix S = StateMatrix::Identity() * h;  // int_0^h exp(A s) ds, summed the same way
  StateMatrix power = StateMatrix::Identity();  // A^k h^k / k!
  for (int k = 1;; ++k) {
    power = power * c.A * (h / k);
    if ((power.array() == 0.0).all()) break;
    if (k == kStates) throw std::invalid_argument("discretise: A is not nilpotent");
    d.A += power;
    S += power * (h / (k + 1));
  }
  d.B = S * c.B;
  return d;
}

const std::vector<std::string>& weight_names() {
  static const std::vector<std::string> names = {
      "log10_Q.pos_xy",  "log10_Q.pos_z",    "log10_Q.vel_xy",   "log10_Q.vel_z",
      "log10_Q.att_rp",  "log10_Q.att_yaw",  "log10_Q.rate_rp",  "log10_Q.rate_yaw",
      "log10_R.thrust",  "log10_R.torque_rp", "log10_R.torque_yaw"};
  return names;
}

Weights weights_from_log10(const double* g) {
  auto w = [&](int i) { return std::pow(10.0, g[i]); };
  Weights out;
  out.Q.setZero();
  out.R.setZero();
  const double q[kStates] = {w(kQPosXY),  w(kQPosXY),  w(kQPosZ),   w(kQAttRP),
                             w(kQAttRP),  w(kQAttYaw), w(kQVelXY),  w(kQVelXY),
                             w(kQVelZ),   w(kQRateRP), w(kQRateRP), w(kQRateYaw)};
  for (int i = 0; i < kStates; ++i) out.Q(i, i) = q[i];
  out.R(0, 0) = w(kRThrust);
  out.R(1, 1) = out.R(2, 2) = w(kRTorqueRP);
  out.R(3, 3) = w(kRTorqueYaw);
  return out;
}

Weights weights_from_log10(const std::vector<double>& g) {
  if (g.size() != static_cast<std::size_t>(kWeights)) {
    std::ostringstream msg;
    msg << "weights: " << kWeights << " log10 weights expected, got " << g.size();
    throw std::invalid_argument(msg.str());
  }
  return weights_from_log10(g.data());
}


Feedforward feedforward(const ControlInput& in, const ControlContext& ctx) {
  const ReferenceSample& r = in.ref;
  const QuadParams& p = ctx.params;
  Feedforward ff;
  // The thrust that flies the reference: a = acc_ref + g e3, floored as the outer loop does.
  const double a[3] = {r.acc[0], r.acc[1], std::max(r.acc[2] + p.g, ctx.outer.thrust_floor)};
  const double norm = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  ff.U[0] = p.m * norm;
  ff.U[3] = p.Jzz * r.ddpsi;
  // The attitude at heading psi_ref whose thrust axis is a (geo's desired attitude): with
  // h = Rz(-psi_ref) a / |a| = Ry(theta) Rx(phi) e3, phi = atan2(-h_y, |(h_x, h_z)|) and
  // theta = atan2(h_x, h_z); then each clipped to the tilt limit, as Eq. 10's command is.
  ff.cpsi = std::cos(r.psi);
  ff.spsi = std::sin(r.psi);
  const double b[3] = {a[0] / norm, a[1] / norm, a[2] / norm};
  const double h[3] = {ff.cpsi * b[0] + ff.spsi * b[1], ff.cpsi * b[1] - ff.spsi * b[0], b[2]};
  const double lim = ctx.outer.tilt_limit;
  ff.phi = std::clamp(kmath::atan2(-h[1], std::sqrt(h[0] * h[0] + h[2] * h[2])), -lim, lim);
  ff.theta = std::clamp(kmath::atan2(h[0], h[2]), -lim, lim);
  ff.psi = r.psi;
  ff.dpsi = r.dpsi;
  return ff;
}

ErrorState error_state(const ControlInput& in, const Feedforward& ff, const ControlContext& ctx) {
  const State& s = in.state;
  const ReferenceSample& r = in.ref;
  const double c = ff.cpsi, sn = ff.spsi;
  ErrorState dx;
  // Position and velocity errors in the heading frame: Rz(-psi_ref) (measured - reference).
  const double ex = s[0] - r.pos[0], ey = s[1] - r.pos[1];
  const double evx = s[6] - r.vel[0], evy = s[7] - r.vel[1];
  dx[0] = c * ex + sn * ey;
  dx[1] = c * ey - sn * ex;
  dx[2] = s[2] - r.pos[2];
  dx[6] = c * evx + sn * evy;
  dx[7] = c * evy - sn * evx;
  dx[8] = s[8] - r.vel[2];
  dx[3] = s[3] - ff.phi;
  dx[4] = s[4] - ff.theta;
  dx[5] = s[5] - ff.psi;
  if (ctx.rigid_body) {
    // The body's rates against those of the feed-forward attitude turning at dpsi_ref.
    const Eigen::Vector3d w = so3::body_rates(in.trig, s[9], s[10], s[11]);
    AngleTrig tf{0.0, 0.0, 0.0, 0.0, sn, c};
    kmath::sincos2(ff.phi, ff.theta, tf.sphi, tf.cphi, tf.sth, tf.cth);
    const Eigen::Vector3d wf = so3::body_rates(tf, 0.0, 0.0, ff.dpsi);
    for (int i = 0; i < 3; ++i) dx[9 + i] = w[i] - wf[i];
  } else {
    // Eq. 1 reads the Euler rates as body rates.
    dx[9] = s[9];
    dx[10] = s[10];
    dx[11] = s[11] - ff.dpsi;
  }
  return dx;
}

Inputs feedback(const Feedforward& ff, const GainMatrix& K, const ErrorState& dx) {
  Inputs u;
  for (int i = 0; i < kInputs; ++i) {
    double sum = 0.0;
    for (int j = 0; j < kStates; ++j) sum += K(i, j) * dx[j];
    u[i] = ff.U[i] - sum;
  }
  return u;
}

}  // namespace quadbench::error_model
