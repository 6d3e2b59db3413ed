#include "batch/batch.hpp"

#include <cmath>
#include <cstdlib>
#include <algorithm>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>

#include "batch/job.hpp"
#include "control/registry.hpp"
#include "model/rigid_body.hpp"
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
  if (__builtin_cpu_supports("avx2"))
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

// SimSummary::reason of a batch::Reason (the texts are the scalar engine's).
const char* reason_text(int r) {
  switch (r) {
    case batch::kNotFinite:
      return stop_reason::kNotFinite;
    case batch::kPhi:
      return stop_reason::kPhi;
    case batch::kTheta:
      return stop_reason::kTheta;
    case batch::kPosition:
      return stop_reason::kPosition;
    case batch::kYaw:
      return stop_reason::kYaw;
    case batch::kThreshold:
      return stop_reason::kThreshold;
    default:
      return "";
  }
}

// Everything of a run that does not depend on the candidate, step by step: the
// reference, the disturbance and the sensors' noise, drawn exactly as the scalar
// loop draws them (their streams depend only on the scenario's seed), in order and
// only as far as some lane has got (Job::extend).
class Tables {
 public:
  Tables(Job& job, const Scenario& sc, const SimConfig& cfg, const Reference& ref)
      : n_(job.n), dt_(cfg.dt), sc_(sc), ref_(ref), noise_stream_(stream_seed(sc.seed, 1)) {
    ref_rows_.reset(new double[static_cast<std::size_t>(n_ + 1) * batch::kRefCols]);
    job.ref = ref_rows_.get();
    if (job.featured) {
      dset_.emplace(featured_disturbances(sc), sc.plant_mass, cfg.dt, sc.seed, &ref);
      if (dset_->empty()) dset_.reset();
    } else if (sc.dist_amplitude != 0.0) {
      paper_.emplace(sc);
    }
    if (dset_ || paper_) {
      dist_.reset(new double[static_cast<std::size_t>(n_) * 6]);
      job.dist = dist_.get();
    }
    if (job.sensing) {
      event_.reset(new unsigned char[static_cast<std::size_t>(n_) * 12]);
      noise_.reset(new double[static_cast<std::size_t>(n_) * 12]);
      job.event = event_.get();
      job.noise = noise_.get();
    }
    sensing_ = job.sensing;
    job.extend = [](void* self, long k) { return static_cast<Tables*>(self)->extend(k); };
    job.tables = this;
  }

  // Rows up to step k (at least), in blocks; returns the first step not drawn.
  long extend(long k) {
    const long upto = std::min(n_, std::max(k, done_ + kBlock - 1));
    for (long i = done_; i <= upto; ++i) {
      reference_row(i);
      if (i == n_) continue;  // the last reference row, at t = duration, is the end check's
      if (dist_) disturbance_row(i);
      if (sensing_) sensor_row(i);
    }
    done_ = std::max(done_, upto + 1);
    return done_;
  }

 private:
  static constexpr long kBlock = 512;

  void reference_row(long k) {
    const ReferenceSample r = ref_.at(static_cast<double>(k) * dt_);
    double* row = ref_rows_.get() + k * batch::kRefCols;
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

  void disturbance_row(long k) {
    double* row = dist_.get() + k * 6;
    const double t = static_cast<double>(k) * dt_;
    if (dset_) {
      const DisturbanceSample d = dset_->sample(t);
      for (int i = 0; i < 3; ++i) {
        row[i] = d.accel[i];
        row[3 + i] = d.wind[i];
      }
    } else {
      const Eigen::Vector3d d = paper_->sample(t);
      for (int i = 0; i < 3; ++i) {
        row[i] = d[i];
        row[3 + i] = 0.0;
      }
    }
  }

  // SensorModel's draws: one sample per component at k = 0 and at each of its group's
  // arrivals, in component order.
  void sensor_row(long k) {
    const SensorConfig& c = sc_.sensors;
    for (int i = 0; i < 12; ++i) {
      const bool event = c.event(i, k);
      event_[k * 12 + i] = event ? 1 : 0;
      noise_[k * 12 + i] =
          event && c.noise_std[i] > 0.0 ? c.noise_std[i] * noise_stream_.normal() : 0.0;
    }
  }

  const long n_;
  const double dt_;
  const Scenario& sc_;
  const Reference& ref_;
  std::optional<DisturbanceSet> dset_;
  std::optional<Disturbance> paper_;
  Stream noise_stream_;
  bool sensing_ = false;
  long done_ = 0;
  std::unique_ptr<double[]> ref_rows_, dist_, noise_;
  std::unique_ptr<unsigned char[]> event_;
};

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
    job.rigid = sc.extras.rigid_body;
    if (job.rigid) {
      const RigidState r0 = rigid_from_state(cfg.initial_state, job.w0);
      for (int i = 0; i < 4; ++i) job.q0[i] = r0[6 + i];
      for (int i = 0; i < 3; ++i) job.om0[i] = r0[10 + i];
    }
    job.sensing = !sc.sensors.ideal();
    job.max_delay = sc.sensors.max_delay();
    for (int i = 0; i < 12; ++i) {
      job.delay[i] = sc.sensors.timing(i).delay_steps;
      job.bias[i] = sc.sensors.bias[i];
      job.noise_std[i] = sc.sensors.noise_std[i];
    }
  }
  Tables tables(job, sc, cfg, ref);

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
