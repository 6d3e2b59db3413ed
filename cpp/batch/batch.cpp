#include "batch/batch.hpp"

#include <cmath>
#include <cstdlib>
#include <map>
#include <stdexcept>

#include "batch/job.hpp"
#include "control/registry.hpp"
#include "sim/cost.hpp"
#include "sim/random.hpp"

namespace quadbench {

namespace {

using batch::Job;
using batch::Law;
using batch::LaneResult;

struct Target {
  const char* name;
  int lanes;
  void (*run)(const Job&);
};

// Best first. A target is listed if this build compiled it and the CPU runs it.
std::vector<Target> available() {
  std::vector<Target> out;
#if defined(QUADBENCH_SIMD_X86)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) out.push_back({"avx512", 8, batch::run_avx512});
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
    out.push_back({"avx2", 4, batch::run_avx2});
  out.push_back({"sse2", 2, batch::run_sse2});
#elif defined(QUADBENCH_SIMD_NEON)
  out.push_back({"neon", 2, batch::run_neon});
#endif
  return out;
}

const std::vector<Target>& targets() {
  static const std::vector<Target> t = available();
  return t;
}

const Target* choose(const std::string& name) {
  if (name == "scalar") return nullptr;
  if (name == "auto" || name.empty()) return targets().empty() ? nullptr : &targets().front();
  for (const Target& t : targets())
    if (name == t.name) return &t;
  std::string allowed = "auto, scalar";
  for (const Target& t : targets()) allowed += std::string(", ") + t.name;
  throw std::invalid_argument("simd target: '" + name + "' is not available; allowed: " +
                              allowed);
}

const Target*& current() {
  static const Target* t = [] {
    const char* env = std::getenv("QUADBENCH_SIMD");
    try {
      return choose(env ? env : "auto");
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("QUADBENCH_SIMD: ") + e.what());
    }
  }();
  return t;
}

const std::map<std::string, Law>& laws() {
  static const std::map<std::string, Law> m = {{"pid", Law::kPid},   {"bsc", Law::kBsc},
                                               {"ibsc", Law::kIbsc}, {"smc", Law::kSmc},
                                               {"ismc", Law::kIsmc}, {"geo", Law::kGeo}};
  return m;
}

batch::Consts consts(const QuadParams& p) {
  return {p.g, p.m, p.Jxx, p.Jyy, p.Jzz, p.Jr, p.kt, p.km, p.l};
}

// The scalar engine's reasons (simulator.cpp), by batch::Reason.
const char* reason_text(int r) {
  switch (r) {
    case batch::kNotFinite:
      return "state is not finite";
    case batch::kPhi:
      return "|phi| reached pi/2";
    case batch::kTheta:
      return "|theta| reached pi/2";
    case batch::kPosition:
      return "position error exceeded its bound";
    case batch::kYaw:
      return "yaw error exceeded its bound";
    case batch::kThreshold:
      return "ITSE exceeded the threshold";
    default:
      return "";
  }
}

// Everything of a run that does not depend on the candidate, step by step: the
// reference, the disturbance and the sensors' noise, drawn exactly as the scalar
// loop draws them (their streams depend only on the scenario's seed).
struct Tables {
  std::vector<double> ref, dist, noise;
  std::vector<unsigned char> event;
};

void fill_tables(Job& job, Tables& tb, const Scenario& sc, const SimConfig& cfg,
                 const Reference& ref) {
  const long n = job.n;
  tb.ref.resize(static_cast<std::size_t>(n + 1) * batch::kRefCols);
  for (long k = 0; k <= n; ++k) {
    const ReferenceSample r = ref.at(static_cast<double>(k) * cfg.dt);
    double* row = tb.ref.data() + k * batch::kRefCols;
    for (int i = 0; i < 3; ++i) {
      row[batch::kPos + i] = r.pos[i];
      row[batch::kVel + i] = r.vel[i];
      row[batch::kAcc + i] = r.acc[i];
    }
    row[batch::kPsi] = r.psi;
    row[batch::kDpsi] = r.dpsi;
    row[batch::kDdpsi] = r.ddpsi;
    row[batch::kSinPsi] = std::sin(r.psi);
    row[batch::kCosPsi] = std::cos(r.psi);
  }
  job.ref = tb.ref.data();

  if (job.featured) {
    DisturbanceSet dset(featured_disturbances(sc), sc.plant_mass, cfg.dt, sc.seed);
    if (!dset.empty()) {
      tb.dist.resize(static_cast<std::size_t>(n) * 6);
      for (long k = 0; k < n; ++k) {
        const DisturbanceSample d = dset.sample(static_cast<double>(k) * cfg.dt);
        for (int i = 0; i < 3; ++i) {
          tb.dist[k * 6 + i] = d.accel[i];
          tb.dist[k * 6 + 3 + i] = d.wind[i];
        }
      }
    }
  } else if (sc.dist_amplitude != 0.0) {
    Disturbance dist(sc);
    tb.dist.assign(static_cast<std::size_t>(n) * 6, 0.0);
    for (long k = 0; k < n; ++k) {
      const Eigen::Vector3d d = dist.sample(static_cast<double>(k) * cfg.dt);
      for (int i = 0; i < 3; ++i) tb.dist[k * 6 + i] = d[i];
    }
  }
  job.dist = tb.dist.empty() ? nullptr : tb.dist.data();

  if (job.sensing) {  // SensorModel's draws: one sample at k = 0 and at each arrival
    const SensorConfig& c = sc.sensors;
    Stream noise(stream_seed(sc.seed, 1));
    tb.event.assign(static_cast<std::size_t>(n), 0);
    tb.noise.assign(static_cast<std::size_t>(n) * 12, 0.0);
    for (long k = 0; k < n; ++k) {
      const long j = k - c.delay_steps;
      if (!(k == 0 || (j > 0 && j % c.sample_steps == 0))) continue;
      tb.event[k] = 1;
      for (int i = 0; i < 12; ++i)
        if (c.noise_std[i] > 0.0) tb.noise[k * 12 + i] = c.noise_std[i] * noise.normal();
    }
    job.event = tb.event.data();
    job.noise = tb.noise.data();
  }
}

}  // namespace

std::vector<std::string> simd_targets() {
  std::vector<std::string> out;
  for (const Target& t : targets()) out.push_back(t.name);
  return out;
}

std::string simd_target() { return current() ? current()->name : "scalar"; }

void set_simd_target(const std::string& name) { current() = choose(name); }

int simd_lanes() { return current() ? current()->lanes : 1; }

bool batch_supported(const std::string& name) { return laws().count(name) > 0; }

std::vector<SimSummary> simulate_batch(const std::string& name, const double* gains,
                                       std::size_t count, const Scenario& sc,
                                       const SimConfig& cfg, const Reference& ref,
                                       const double* thresholds) {
  const auto law = laws().find(name);
  if (law == laws().end())
    throw std::invalid_argument("simulate_batch: '" + name + "' has no batched kernel");
  const Target* target = current();
  if (!target) throw std::invalid_argument("simulate_batch: the batched engine is off (scalar)");
  validate(cfg);
  validate(sc);

  Job job;
  job.law = law->second;
  job.n_params = param_spec(name).size();
  job.per_axis = job.law == Law::kGeo ? 0 : job.n_params / 6;
  job.count = static_cast<long>(count);
  job.gains = gains;
  std::vector<double> limits(count, cfg.itse_threshold);
  if (thresholds) limits.assign(thresholds, thresholds + count);
  job.thresholds = limits.data();
  std::vector<LaneResult> results(count);
  job.out = results.data();

  job.n = step_count(cfg);
  job.dt = cfg.dt;
  job.mass = sc.plant_mass;
  job.featured = sc.featured();
  const QuadParams& plant = job.featured ? sc.plant : cfg.params;
  job.plant = consts(plant);
  job.model = consts(cfg.params);
  job.tilt_limit = cfg.outer.tilt_limit;
  job.tan_tilt = std::tan(cfg.outer.tilt_limit);
  job.thrust_floor = cfg.outer.thrust_floor;
  job.corner_scale = cfg.corner_scale;
  job.exact_rates = cfg.exact_position_rates;
  job.limited = std::isfinite(sc.max_rotor_speed);
  job.max_rotor_speed = sc.max_rotor_speed;
  job.pos_bound = cfg.position_error_bound;
  job.yaw_bound = cfg.yaw_error_bound;
  for (int i = 0; i < 12; ++i) job.s0[i] = cfg.initial_state[i];
  if (job.featured) {
    job.lag = sc.extras.motor_tau > 0.0;
    job.extended = job.lag || !sc.extras.drag.isZero(0.0);
    job.motor_tau = sc.extras.motor_tau;
    for (int i = 0; i < 3; ++i) job.drag[i] = sc.extras.drag[i];
    job.w0 = std::sqrt(sc.plant_mass * plant.g / (4.0 * plant.kt));
    job.sensing = !sc.sensors.ideal();
    job.delay = sc.sensors.delay_steps;
    for (int i = 0; i < 12; ++i) {
      job.bias[i] = sc.sensors.bias[i];
      job.noise_std[i] = sc.sensors.noise_std[i];
    }
  }
  Tables tables;
  fill_tables(job, tables, sc, cfg, ref);

  target->run(job);

  const double bound = stable_itse_bound(cfg.duration, cfg.position_error_bound,
                                         cfg.outer.tilt_limit, cfg.yaw_error_bound);
  std::vector<SimSummary> out(count);
  for (std::size_t i = 0; i < count; ++i) {
    const LaneResult& r = results[i];
    SimSummary& s = out[i];
    s.itse = r.itse;
    s.status = static_cast<Status>(r.status);
    s.reason = reason_text(r.reason);
    s.t_end = r.t_end;
    s.steps = r.steps;
    s.cost = s.status == Status::kDiverged ? divergence_penalty(r.t_end, cfg.duration, bound)
                                           : r.itse;
    s.effort.peak_thrust = r.peak_thrust;
    s.effort.peak_rotor_speed = r.peak_rotor_speed;
    s.effort.thrust_dev_sq = r.thrust_dev_sq;
    s.effort.rotor_energy = r.rotor_energy;
  }
  return out;
}

}  // namespace quadbench
