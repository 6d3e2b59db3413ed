#include "sim/simulator.hpp"

#include <array>
#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "control/axis_loop.hpp"
#include "sim/cost.hpp"
#include "model/mixing.hpp"
#include "model/plant_ext.hpp"
#include "model/rigid_body.hpp"
#include "model/rk4.hpp"
#include "sim/random.hpp"

namespace quadbench {

namespace {

constexpr double kHalfPi = 1.5707963267948966;

[[noreturn]] void bad(const std::string& name, double value, const std::string& allowed) {
  std::ostringstream msg;
  msg << name << ": " << value << " is not allowed; " << allowed;
  throw std::invalid_argument(msg.str());
}

// Why state s (with position error norm pos_err and yaw error e_psi) is no
// longer a valid flight, or nullptr.
[[gnu::always_inline]] inline const char* divergence(const State& s, double pos_err, double e_psi,
                                                    const SimConfig& cfg) {
  if (!s.allFinite()) return stop_reason::kNotFinite;
  if (std::abs(s[3]) >= kHalfPi) return stop_reason::kPhi;
  if (std::abs(s[4]) >= kHalfPi) return stop_reason::kTheta;
  if (!(pos_err <= cfg.position_error_bound)) return stop_reason::kPosition;
  if (!(std::abs(e_psi) <= cfg.yaw_error_bound)) return stop_reason::kYaw;
  return nullptr;
}

}  // namespace

const char* status_name(Status s) {
  switch (s) {
    case Status::kOk:
      return "ok";
    case Status::kDiverged:
      return "diverged";
    case Status::kAbandoned:
      return "abandoned";
  }
  return "unknown";
}

void Recording::reserve(long n) {
  t.reserve(n);
  state.reserve(12 * n);
  reference.reserve(4 * n);
  command.reserve(2 * n);
  inputs.reserve(4 * n);
  errors.reserve(6 * n);
  rotor.reserve(4 * n);
}

long step_count(const SimConfig& cfg) { return std::lround(cfg.duration / cfg.dt); }

void validate(const SimConfig& cfg) {
  if (!std::isfinite(cfg.duration) || cfg.duration <= 0.0 || cfg.duration > 3600.0)
    bad("duration", cfg.duration, "allowed: 0 < duration <= 3600 s");
  if (!std::isfinite(cfg.dt) || cfg.dt <= 0.0 || cfg.dt > 0.01)
    bad("dt", cfg.dt, "allowed: 0 < dt <= 0.01 s");
  const double ratio = cfg.duration / cfg.dt;
  if (std::abs(ratio - std::round(ratio)) > 1e-6 * std::max(1.0, ratio) || ratio < 1.0)
    bad("dt", cfg.dt,
        "it must divide duration (" + std::to_string(cfg.duration) +
            " s) into a whole number of steps");
  if (ratio > 1e8) bad("dt", cfg.dt, "duration / dt must be at most 1e8 steps");
  if (std::isnan(cfg.itse_threshold) || cfg.itse_threshold <= 0.0)
    bad("itse_threshold", cfg.itse_threshold, "allowed: a number > 0 (or none)");
  if (!(cfg.position_error_bound > 0.0))
    bad("position_error_bound", cfg.position_error_bound, "allowed: > 0 m");
  if (!(cfg.outer.tilt_limit > 0.0 && cfg.outer.tilt_limit < kHalfPi))
    bad("tilt_limit", cfg.outer.tilt_limit, "allowed: 0 < tilt_limit < pi/2 rad");
  if (!(cfg.outer.thrust_floor > 0.0 && std::isfinite(cfg.outer.thrust_floor)))
    bad("thrust_floor", cfg.outer.thrust_floor, "allowed: a finite number > 0 m/s^2");
  if (!cfg.initial_state.allFinite() || std::abs(cfg.initial_state[3]) >= kHalfPi ||
      std::abs(cfg.initial_state[4]) >= kHalfPi)
    throw std::invalid_argument("initial_state: must be finite with |phi|, |theta| < pi/2");
}

void validate(const Scenario& sc) {
  if (!std::isfinite(sc.plant_mass) || sc.plant_mass <= 0.0)
    bad("plant_mass", sc.plant_mass, "allowed: a finite mass > 0 kg");
  if (!std::isfinite(sc.dist_amplitude) || sc.dist_amplitude < 0.0)
    bad("dist_amplitude", sc.dist_amplitude, "allowed: a finite number >= 0");
  if (!std::isfinite(sc.dist_frequency))
    bad("dist_frequency", sc.dist_frequency, "allowed: a finite number");
  if (!(sc.max_rotor_speed > 0.0))
    bad("max_rotor_speed", sc.max_rotor_speed, "allowed: > 0 rad/s (or inf)");
}

namespace {

template <bool ExactRates>
inline ControlOutput advance(BasicAxisLoop<ExactRates>& law, const ControlInput& in) {
  return law.advance(in);
}
inline ControlOutput advance(std::unique_ptr<ControlRun>& law, const ControlInput& in) {
  return law->step(in);
}

// The closed loop; start() gives the law's per-run state, at rest. A template so
// that the paper's five laws run as the concrete AxisLoop with its step inlined
// (their output then never goes through memory: 4 % faster than the virtual call,
// measured); every other law is stepped through ControlRun's virtual step(). Each
// instantiation is optimised on its own. Featured = false is the paper's ideal plant,
// exactly as it always ran; Featured = true adds what a scenario file can ask for
// (sensors between plant and law, the disturbance set, rotor lag and drag integrated
// as the extended plant), compiled away from the plain loop.
template <bool Featured, class Start>
[[gnu::noinline]] SimSummary run_loop(Start&& start, const Scenario& sc, const SimConfig& cfg,
                                      const Reference& ref, Recording* rec) {
  auto law = start();
  const QuadParams& p = Featured ? sc.plant : cfg.params;  // the plant and its rotors
  const double dt = cfg.dt;
  const long n = step_count(cfg);
  const bool limited = std::isfinite(sc.max_rotor_speed);
  if (rec) rec->reserve(n);

  // The plain loop draws the paper's disturbance; the featured one the disturbance set
  // and the sensors. Each is built only in the loop that uses it.
  std::optional<Disturbance> disturbance;
  std::optional<DisturbanceSet> dset;
  std::optional<SensorModel> sensors;
  if constexpr (Featured) {
    dset.emplace(featured_disturbances(sc), sc.plant_mass, dt, sc.seed, &ref);
    sensors.emplace(sc.sensors, stream_seed(sc.seed, 1));
  } else {
    disturbance.emplace(sc);
  }
  [[maybe_unused]] const bool lag = sc.extras.motor_tau > 0.0;
  [[maybe_unused]] const bool rigid = sc.extras.rigid_body;
  [[maybe_unused]] const bool extended = lag || !sc.extras.drag.isZero(0.0);
  [[maybe_unused]] ExtState xs = ExtState::Zero();
  [[maybe_unused]] RigidState rs = RigidState::Zero();
  if (Featured) {
    // Rotors start at the plant's hover speed: the vehicle is flying when the run starts.
    const double hover = std::sqrt(sc.plant_mass * p.g / (4.0 * p.kt));
    xs.head<12>() = cfg.initial_state;
    xs.tail<4>().setConstant(hover);
    if (rigid) rs = rigid_from_state(cfg.initial_state, hover);
  }

  const double hover_thrust = sc.plant_mass * p.g;
  State s = cfg.initial_state;
  double wr_prev = 0.0;  // the previous step's Wr: this step's depends on the U being computed
  std::array<double, 4> w_prev;  // the rotors' speeds as the law sees them (ControlInput)
  w_prev.fill(std::sqrt(hover_thrust / (4.0 * p.kt)));
  SimSummary out;
  PlantInput in;

  auto finish = [&](Status st, const std::string& why, double t) {
    out.status = st;
    out.reason = why;
    out.t_end = t;
  };

  for (long k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    const ReferenceSample r = ref.at(t);
    std::array<double, kAxes> e;
    e[kX] = r.pos[0] - s[0];
    e[kY] = r.pos[1] - s[1];
    e[kZ] = r.pos[2] - s[2];
    e[kPsi] = r.psi - s[5];
    const double pos_err = std::sqrt(e[kX] * e[kX] + e[kY] * e[kY] + e[kZ] * e[kZ]);
    if (const char* why = divergence(s, pos_err, e[kPsi], cfg)) {
      out.steps = k;
      finish(Status::kDiverged, why, t);
      break;
    }

    const AngleTrig trig = AngleTrig::of(s);
    ControlOutput u;
    if constexpr (Featured) {
      // The law sees the sensors' view; the cost, the true state.
      const State& seen = sensors->measure(k, s);
      if (lag) {  // the gyroscopic term's Wr from the rotors' actual speeds
        const Eigen::Vector4d w = rigid ? Eigen::Vector4d(rs.tail<4>()) : Eigen::Vector4d(xs.tail<4>());
        wr_prev = -w[0] + w[1] - w[2] + w[3];
        for (int i = 0; i < 4; ++i) w_prev[i] = w[i];
      }
      u = advance(law, ControlInput{t, seen, AngleTrig::of(seen), r, wr_prev, w_prev});
    } else {
      u = advance(law, ControlInput{t, s, trig, r, wr_prev, w_prev});
    }
    // Attitude errors against the commanded (saturated) attitude (Eq. 68).
    e[kPhi] = u.phi_d - s[3];
    e[kTheta] = u.theta_d - s[4];
    // Element by element: a vector copy would load the law's U with wider loads than
    // the scalar stores that wrote it, which stalls store forwarding (~4 % slower).
    for (int i = 0; i < 4; ++i) in.U[i] = u.U[i];

    Rotors rot = rotors_for(p, in.U, sc.max_rotor_speed);
    if (limited || (Featured && rigid)) in.U = inputs_from_speeds_squared(p, rot.w.cwiseAbs2());
    in.wr = rot.wr;
    wr_prev = rot.wr;
    for (int i = 0; i < 4; ++i) w_prev[i] = rot.w[i];
    [[maybe_unused]] DisturbanceSample ds;
    [[maybe_unused]] const Eigen::Vector4d w_cmd = rot.w;
    if constexpr (Featured) {
      ds = dset->sample(t);
      in.dist = ds.accel;
      if (lag) {  // what acts at this step's start: the rotors' actual speeds
        rot.w = rigid ? Eigen::Vector4d(rs.tail<4>()) : Eigen::Vector4d(xs.tail<4>());
        in.U = inputs_from_speeds_squared(p, rot.w.cwiseAbs2());
      }
    } else {
      in.dist = disturbance->sample(t);
    }

    out.itse += itse_term(t, e, dt);
    out.effort.add(in.U[0], rot.w.data(), hover_thrust, p.km, dt);
    out.steps = k + 1;
    if (rec) {
      rec->t.push_back(t);
      rec->state.insert(rec->state.end(), s.data(), s.data() + 12);
      rec->reference.insert(rec->reference.end(), {r.pos[0], r.pos[1], r.pos[2], r.psi});
      rec->command.insert(rec->command.end(), {u.phi_d, u.theta_d});
      rec->inputs.insert(rec->inputs.end(), in.U.data(), in.U.data() + 4);
      rec->errors.insert(rec->errors.end(), e.begin(), e.end());
      rec->rotor.insert(rec->rotor.end(), rot.w.data(), rot.w.data() + 4);
    }
    if (out.itse > cfg.itse_threshold) {
      finish(Status::kAbandoned, stop_reason::kThreshold, t);
      break;
    }

    if constexpr (Featured) {
      if (rigid || extended) {
        ExtInput xin;
        xin.w_cmd = w_cmd;
        xin.U = in.U;
        xin.wr = in.wr;
        xin.wind = ds.wind;
        xin.dist = ds.accel;
        if (rigid) {
          if (!lag) rs.tail<4>() = w_cmd;
          rs = rk4_rigid_step(p, sc.plant_mass, sc.extras, rs, xin, dt);
          s = state_from_rigid(rs, s[5]);
          continue;
        }
        xs.head<12>() = s;
        if (!lag) xs.tail<4>() = w_cmd;
        xs = rk4_ext_step(p, sc.plant_mass, sc.extras, xs, xin, dt);
        s = xs.head<12>();
        continue;
      }
    }
    s = rk4_plant_step(p, sc.plant_mass, s, trig, in, dt);
  }

  if (out.status == Status::kOk && out.steps == n) {
    // The last step's result, at t = duration, must be a valid flight too.
    const double T = static_cast<double>(n) * dt;
    const ReferenceSample r = ref.at(T);
    const double pos_err = (r.pos - s.head<3>()).norm();
    if (const char* why = divergence(s, pos_err, r.psi - s[5], cfg))
      finish(Status::kDiverged, why, T);
    else
      out.t_end = T;
  }

  if (out.status == Status::kDiverged) {
    const double bound = stable_itse_bound(cfg.duration, cfg.position_error_bound,
                                           cfg.outer.tilt_limit, cfg.yaw_error_bound);
    out.cost = divergence_penalty(out.t_end, cfg.duration, bound);
  } else {
    out.cost = out.itse;
  }
  return out;
}

template <class Start>
SimSummary dispatch(Start&& start, const Scenario& sc, const SimConfig& cfg, const Reference& ref,
                    Recording* rec) {
  if (sc.featured()) return run_loop<true>(start, sc, cfg, ref, rec);
  return run_loop<false>(start, sc, cfg, ref, rec);
}

}  // namespace

ControlContext control_context(const Scenario& sc, const SimConfig& cfg) {
  return ControlContext{cfg.params,           cfg.outer,
                        cfg.dt,               cfg.corner_scale,
                        cfg.exact_position_rates, sc.extras.rigid_body,
                        sc.max_rotor_speed};
}

SimSummary simulate(const Controller& ctrl, const Scenario& sc, const SimConfig& cfg,
                    const Reference& ref, Recording* rec) {
  const ControlContext ctx = control_context(sc, cfg);
  if (const auto* axis = dynamic_cast<const AxisController*>(&ctrl)) {
    if (cfg.exact_position_rates)
      return dispatch([&] { return ExactRatesAxisLoop(*axis, ctx); }, sc, cfg, ref, rec);
    return dispatch([&] { return AxisLoop(*axis, ctx); }, sc, cfg, ref, rec);
  }
  return dispatch([&] { return ctrl.start(ctx); }, sc, cfg, ref, rec);
}

std::vector<double> integrate_plant(const State& s0, const std::vector<double>& inputs, double dt,
                                    double mass, const std::vector<double>& disturbance,
                                    const QuadParams& p) {
  const std::size_t n = inputs.size() / 4;
  std::vector<double> out;
  out.reserve(12 * (n + 1));
  State s = s0;
  out.insert(out.end(), s.data(), s.data() + 12);
  PlantInput in;
  for (std::size_t k = 0; k < n; ++k) {
    in.U = Inputs(inputs[4 * k], inputs[4 * k + 1], inputs[4 * k + 2], inputs[4 * k + 3]);
    in.wr = rotors_for(p, in.U).wr;
    if (!disturbance.empty())
      in.dist = {disturbance[3 * k], disturbance[3 * k + 1], disturbance[3 * k + 2]};
    s = rk4_plant_step(p, mass, s, AngleTrig::of(s), in, dt);
    out.insert(out.end(), s.data(), s.data() + 12);
  }
  return out;
}

}  // namespace quadbench
