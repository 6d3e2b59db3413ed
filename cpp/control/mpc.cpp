#include "control/mpc.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "control/riccati.hpp"

namespace quadbench {

namespace {

namespace em = error_model;
constexpr int N = MpcController::kHorizon;

bool same_model(const QuadParams& a, const QuadParams& b) {
  return a.m == b.m && a.g == b.g && a.Jxx == b.Jxx && a.Jyy == b.Jyy && a.Jzz == b.Jzz;
}

// The four subsystems of the hover model (error-state indices, error_model.hpp): each one's
// states, its input and its tilt-limited angle.
struct SubsystemDef {
  std::vector<int> states;
  int input;
  int attitude;
};
const std::array<SubsystemDef, 4>& subsystem_defs() {
  static const std::array<SubsystemDef, 4> defs = {{
      {{0, 6, 4, 10}, 2, 2},  // forward: x, vx, theta, q; U3; theta
      {{1, 7, 3, 9}, 1, 2},   // lateral: y, vy, phi, p; U2; phi
      {{2, 8}, 0, -1},        // vertical: z, vz; U1
      {{5, 11}, 3, -1},       // yaw: psi, r; U4
  }};
  return defs;
}

// A subsystem's condensed QP: x_k = A^k x_0 + sum_{j<k} A^(k-1-j) B u_j (k = 1..N), cost
// sum_{k<N} x_k^T Q x_k + u_k^T R u_k + x_N^T P x_N = 1/2 u^T H u + f^T u + const.
void condense(MpcSubsystem& s, const Eigen::MatrixXd& Q, double R, const qp::Settings& settings) {
  const int ns = static_cast<int>(s.states.size());
  std::vector<Eigen::MatrixXd> pw(N + 1);  // A^k
  pw[0] = Eigen::MatrixXd::Identity(ns, ns);
  for (int k = 1; k <= N; ++k) pw[k] = pw[k - 1] * s.A;
  Eigen::MatrixXd Phi(N * ns, ns), Gam = Eigen::MatrixXd::Zero(N * ns, N);
  for (int k = 1; k <= N; ++k) {
    Phi.middleRows((k - 1) * ns, ns) = pw[k];
    for (int j = 0; j < k; ++j) Gam.block((k - 1) * ns, j, ns, 1) = pw[k - 1 - j] * s.B;
  }
  Eigen::MatrixXd Qbar = Eigen::MatrixXd::Zero(N * ns, N * ns);
  for (int k = 0; k < N; ++k) Qbar.block(k * ns, k * ns, ns, ns) = k + 1 < N ? Q : s.P;
  const Eigen::MatrixXd GtQ = Gam.transpose() * Qbar;
  s.H = 2.0 * (GtQ * Gam + R * Eigen::MatrixXd::Identity(N, N));
  s.H = 0.5 * (s.H + s.H.transpose()).eval();
  s.F = 2.0 * GtQ * Phi;
  Eigen::MatrixXd Aqp;
  if (s.attitude >= 0) {
    s.Phi_att.resize(N, ns);
    s.G_att.resize(N, N);
    for (int k = 0; k < N; ++k) {
      s.Phi_att.row(k) = Phi.row(k * ns + s.attitude);
      s.G_att.row(k) = Gam.row(k * ns + s.attitude);
    }
    Aqp.resize(2 * N, N);
    Aqp << Eigen::MatrixXd::Identity(N, N), s.G_att;
  } else {
    Aqp = Eigen::MatrixXd::Identity(N, N);
  }
  s.qp = qp::QpMatrices(s.H, Aqp, settings);
}

class MpcRun final : public ControlRun {
 public:
  MpcRun(std::shared_ptr<const MpcDesign> d, const ControlContext& ctx)
      : d_(std::move(d)), ctx_(ctx) {
    mpc_input_bounds(ctx.params, ctx.max_rotor_speed, lower_, upper_);
    for (int i = 0; i < 4; ++i) warm_[i] = qp::QpWarm(d_->sub[i].qp);
  }

  ControlOutput step(const ControlInput& in) override {
    if (step_++ % d_->hold == 0) held_ = solve(in);  // sample and hold
    return held_;
  }

 private:
  ControlOutput solve(const ControlInput& in) {
    const em::Feedforward ff = em::feedforward(in, ctx_);
    const em::ErrorState dx = em::error_state(in, ff, ctx_);
    const double tilt = ctx_.outer.tilt_limit;
    ControlOutput out;
    out.U = ff.U;
    out.phi_d = ff.phi;
    out.theta_d = ff.theta;
    for (int s = 0; s < 4; ++s) {
      const MpcSubsystem& sub = d_->sub[s];
      const int ns = static_cast<int>(sub.states.size());
      const int in_i = sub.input;
      double x0[4], f[N], u[N], lo[2 * N], hi[2 * N];
      for (int j = 0; j < ns; ++j) x0[j] = dx[sub.states[j]];
      for (int i = 0; i < N; ++i) {
        double sum = 0.0;
        for (int j = 0; j < ns; ++j) sum += sub.F(i, j) * x0[j];
        f[i] = sum;
      }
      // The input's bounds as bounds on its deviation from the feed-forward, every step.
      const double dlo = lower_[in_i] - ff.U[in_i], dhi = upper_[in_i] - ff.U[in_i];
      for (int k = 0; k < N; ++k) {
        lo[k] = dlo;
        hi[k] = dhi;
      }
      // The tilt limit on the predicted angle: |angle_ff + Phi_att x0 + G_att u| <= tilt.
      const double att_ff = s == MpcController::kForward ? ff.theta : ff.phi;
      double free0 = 0.0;
      if (sub.attitude >= 0) {
        for (int k = 0; k < N; ++k) {
          double c = 0.0;
          for (int j = 0; j < ns; ++j) c += sub.Phi_att(k, j) * x0[j];
          if (k == 0) free0 = c;
          lo[N + k] = -tilt - att_ff - c;
          hi[N + k] = tilt - att_ff - c;
        }
      }
      qp::solve(sub.qp, warm_[s], f, lo, hi, u);
      // The box holds exactly on the applied input (the solver's rows hold to its tolerance).
      out.U[in_i] = std::min(std::max(ff.U[in_i] + u[0], lower_[in_i]), upper_[in_i]);
      const double du0 = out.U[in_i] - ff.U[in_i];
      // The commanded attitude: the angle the plan reaches at the next solve.
      if (sub.attitude >= 0) {
        const double angle = att_ff + free0 + sub.G_att(0, 0) * du0;
        (s == MpcController::kForward ? out.theta_d : out.phi_d) = angle;
      }
    }
    return out;
  }

  const std::shared_ptr<const MpcDesign> d_;
  const ControlContext ctx_;
  double lower_[4], upper_[4];
  std::array<qp::QpWarm, 4> warm_;
  long step_ = 0;
  ControlOutput held_;
};

}  // namespace

void mpc_input_bounds(const QuadParams& p, double w_max, double lower[4], double upper[4]) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  const double w2 = w_max * w_max;
  const bool capped = std::isfinite(w_max);
  lower[0] = 0.0;  // no negative thrust, cap or not
  upper[0] = capped ? 4.0 * p.kt * w2 : inf;
  const double torque = capped ? p.l * p.kt * w2 : inf;
  const double yaw = capped ? 2.0 * p.km * w2 : inf;
  lower[1] = lower[2] = -torque;
  upper[1] = upper[2] = torque;
  lower[3] = -yaw;
  upper[3] = yaw;
}

MpcDesign mpc_design(const std::vector<double>& gains, const QuadParams& p, double dt,
                     const qp::Settings& settings) {
  check_gains(MpcController::Spec(), gains);
  if (!(dt > 0.0) || !std::isfinite(dt)) {
    std::ostringstream msg;
    msg << "mpc: the control step dt = " << dt << " must be positive and finite";
    throw std::invalid_argument(msg.str());
  }
  MpcDesign d;
  d.dt = dt;
  d.hold = static_cast<int>(std::max(1L, std::lround(MpcController::kPeriod / dt)));
  d.h = d.hold * dt;
  d.model = em::discretise(em::continuous_model(p), d.h);
  d.weights = em::weights_from_log10(gains);
  const DareSolution dare = solve_dare(d.model.A, d.model.B, d.weights.Q, d.weights.R);
  d.P = dare.P;
  d.K = dare.K;
  const auto& defs = subsystem_defs();
  for (int s = 0; s < 4; ++s) {
    MpcSubsystem& sub = d.sub[s];
    sub.states = defs[s].states;
    sub.input = defs[s].input;
    sub.attitude = defs[s].attitude;
    const int ns = static_cast<int>(sub.states.size());
    sub.A.resize(ns, ns);
    sub.B.resize(ns, 1);
    sub.P.resize(ns, ns);
    Eigen::MatrixXd Q(ns, ns);
    for (int i = 0; i < ns; ++i) {
      sub.B(i, 0) = d.model.B(sub.states[i], sub.input);
      for (int j = 0; j < ns; ++j) {
        sub.A(i, j) = d.model.A(sub.states[i], sub.states[j]);
        sub.P(i, j) = d.P(sub.states[i], sub.states[j]);
        Q(i, j) = d.weights.Q(sub.states[i], sub.states[j]);
      }
    }
    condense(sub, Q, d.weights.R(sub.input, sub.input), settings);
  }
  // The split is exact: no entry of A, B (or Q, R: diagonal) couples two subsystems.
  std::array<int, em::kStates> owner{};
  for (int s = 0; s < 4; ++s)
    for (int i : d.sub[s].states) owner[i] = s;
  for (int i = 0; i < em::kStates; ++i) {
    for (int j = 0; j < em::kStates; ++j)
      if (owner[i] != owner[j] && d.model.A(i, j) != 0.0)
        throw std::logic_error("mpc: the hover model is not block-diagonal");
    for (int k = 0; k < em::kInputs; ++k)
      if (d.sub[owner[i]].input != k && d.model.B(i, k) != 0.0)
        throw std::logic_error("mpc: the hover model is not block-diagonal");
  }
  return d;
}

MpcController::MpcController(const std::vector<double>& gains)
    : gains_(gains),
      design_(std::make_shared<const MpcDesign>(
          mpc_design(gains, QuadParams(), ControlContext().dt))) {}

const ParamSpec& MpcController::Spec() {
  // The lqr's: log10 of the diagonal weights, each in [-4, 6] (docs/model.md, "lqr").
  static const ParamSpec spec = [] {
    const std::vector<std::string>& names = em::weight_names();
    return spec_from_names("mpc", names, std::vector<double>(names.size(), em::kLogLower),
                           std::vector<double>(names.size(), em::kLogUpper));
  }();
  return spec;
}

std::unique_ptr<ControlRun> MpcController::start(const ControlContext& ctx) const {
  if (ctx.dt == design_->dt && same_model(ctx.params, QuadParams()))
    return std::make_unique<MpcRun>(design_, ctx);
  return std::make_unique<MpcRun>(
      std::make_shared<const MpcDesign>(mpc_design(gains_, ctx.params, ctx.dt)), ctx);
}

}  // namespace quadbench
