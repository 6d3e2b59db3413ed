// A PD law in C++, flown by quadbench as a plugin: the law of examples/pd.py, with the
// same parameter names, bounds and defaults and the same arithmetic in the same order,
// so that it flies the Python PD's runs bit for bit at engine speed.
//
// Position PD -> virtual accelerations ux, uy, uz -> the commanded attitude of Eq. 10
// and the thrust of Eq. 12 -> attitude PD torques. Build and fly it:
//
//   python -P -m pyquad.build_law examples/plugin/pd.cpp -o pd_plugin.so
//   quadbench simulate --ctrl ./pd_plugin.so:pd_cpp   # with its defaults
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "control/plugin.hpp"

namespace {

using quadbench::ControlContext;
using quadbench::ControlInput;
using quadbench::ControlOutput;
using quadbench::ControlRun;

constexpr double kM = 5.2, kG = 9.81;                       // kg, m/s^2: Table 1
constexpr double kJxx = 3.8e-3, kJyy = 3.8e-3, kJzz = 7.1e-3;  // kg m^2
constexpr double kTiltLimit = 0.7853981633974483;           // rad, pi / 4
constexpr double kThrustFloor = 0.981;                      // m/s^2: uz + g is floored here

struct Gains {
  double kp_pos[3], kd_pos[3], kp_att[3], kd_att[3];
};

// A PD keeps nothing between steps: its run is its gains.
class PdRun final : public ControlRun {
 public:
  explicit PdRun(const Gains& g) : g_(g) {}

  ControlOutput step(const ControlInput& in) override {
    const auto& s = in.state;
    const auto& r = in.ref;
    const double x = s[0], y = s[1], z = s[2], phi = s[3], theta = s[4], psi = s[5];
    const double dx = s[6], dy = s[7], dz = s[8], dphi = s[9], dtheta = s[10], dpsi = s[11];
    const double* kp = g_.kp_pos;
    const double* kd = g_.kd_pos;
    // Position PD with the reference acceleration fed forward (Eq. 2).
    const double ux = r.acc[0] + kp[0] * (r.pos[0] - x) + kd[0] * (r.vel[0] - dx);
    const double uy = r.acc[1] + kp[1] * (r.pos[1] - y) + kd[1] * (r.vel[1] - dy);
    const double uz = r.acc[2] + kp[2] * (r.pos[2] - z) + kd[2] * (r.vel[2] - dz);
    // Commanded attitude (Eq. 10 and the singularity-free Eq. 8/9), tilt-limited.
    const double lift = std::max(uz + kG, kThrustFloor);
    const double a = ux / lift, b = uy / lift;
    const double sp = std::sin(r.psi), cp = std::cos(r.psi);
    double theta_d = std::atan(a * cp + b * sp);
    double phi_d = std::atan(std::cos(theta_d) * (a * sp - b * cp));
    theta_d = std::min(std::max(theta_d, -kTiltLimit), kTiltLimit);
    phi_d = std::min(std::max(phi_d, -kTiltLimit), kTiltLimit);
    // Thrust (Eq. 12) with the measured attitude; attitude PD torques.
    ControlOutput out;
    out.U[0] = lift * kM / (std::cos(phi) * std::cos(theta));
    kp = g_.kp_att;
    kd = g_.kd_att;
    out.U[1] = kJxx * (kp[0] * (phi_d - phi) - kd[0] * dphi);
    out.U[2] = kJyy * (kp[1] * (theta_d - theta) - kd[1] * dtheta);
    out.U[3] = kJzz * (kp[2] * (r.psi - psi) - kd[2] * dpsi);
    out.phi_d = phi_d;
    out.theta_d = theta_d;
    return out;
  }

 private:
  Gains g_;
};

// gains: x.kp, x.kd, y.kp, y.kd, z.kp, z.kd, phi.kp, phi.kd, theta.kp, ..., psi.kd.
class Pd final : public quadbench::PluginController {
 public:
  explicit Pd(const std::vector<double>& gains) {
    for (int i = 0; i < 3; ++i) {
      g_.kp_pos[i] = gains[2 * i];
      g_.kd_pos[i] = gains[2 * i + 1];
      g_.kp_att[i] = gains[6 + 2 * i];
      g_.kd_att[i] = gains[7 + 2 * i];
    }
  }
  std::unique_ptr<ControlRun> start(const ControlContext&) const override {
    return std::make_unique<PdRun>(g_);
  }

 private:
  Gains g_;
};

const quadbench_param kParams[] = {
    {"x.kp", 0.0, 100.0},   {"x.kd", 0.0, 100.0},     {"y.kp", 0.0, 100.0},
    {"y.kd", 0.0, 100.0},   {"z.kp", 0.0, 100.0},     {"z.kd", 0.0, 100.0},
    {"phi.kp", 0.0, 1e4},   {"phi.kd", 0.0, 200.0},   {"theta.kp", 0.0, 1e4},
    {"theta.kd", 0.0, 200.0}, {"psi.kp", 0.0, 1e4},   {"psi.kd", 0.0, 200.0},
};
// Position: wn = 4 rad/s; attitude: wn = 20 rad/s; both critically damped.
const double kDefaults[] = {16.0, 8.0, 16.0, 8.0, 16.0, 8.0,
                            400.0, 40.0, 400.0, 40.0, 400.0, 40.0};

}  // namespace

QUADBENCH_PLUGIN(QUADBENCH_LAW(Pd, "pd_cpp", "PD position and attitude (examples/pd.py in C++)",
                               kParams, kDefaults))
