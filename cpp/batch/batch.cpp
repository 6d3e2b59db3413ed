#include "batch/batch.hpp"

#include "batch/lane_consts.hpp"

#include <cmath>
#include <cstdlib>
#include <algorithm>
#include <map>
#include <atomic>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <tuple>
#include <stdexcept>
#include <system_error>

#include "batch/job.hpp"
#include "batch/tables.hpp"
#include "control/registry.hpp"
#include "model/rigid_body.hpp"
#include "sim/cost.hpp"
#include "sim/random.hpp"

namespace quadbench {

namespace {

using batch::Job;
using batch::Law;
using batch::LaneResult;
using batch::Setup;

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
  static const std::map<std::string, Law> m = {
#define QUADBENCH_LANE_NAME(e, name, lane) {name, Law::e},
      QUADBENCH_LANE_LAWS(QUADBENCH_LANE_NAME)
#undef QUADBENCH_LANE_NAME
  };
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

// A run's setup (job.hpp): what its lanes read of its scenario, config and seed.
batch::Setup make_setup(const Scenario& sc, const SimConfig& cfg) {
  batch::Setup su;
  su.mass = sc.plant_mass;
  const bool featured = sc.featured();
  const QuadParams& plant = featured ? sc.plant : cfg.params;
  su.plant = consts(plant);
  su.model = consts(cfg.params);
  su.tilt_limit = cfg.outer.tilt_limit;
  su.tan_tilt = std::tan(cfg.outer.tilt_limit);
  su.thrust_floor = cfg.outer.thrust_floor;
  su.corner_scale = cfg.corner_scale;
  su.max_rotor_speed = sc.max_rotor_speed;
  for (int i = 0; i < 12; ++i) su.s0[i] = cfg.initial_state[i];
  // The rotors' speeds a law sees at step 0 (ControlInput::w_prev), as the scalar loop
  // starts them: the hover of the plant flown (the paper's plant too).
  su.w0 = std::sqrt(sc.plant_mass * plant.g / (4.0 * plant.kt));
  if (featured) {
    su.motor_tau = sc.extras.motor_tau;
    for (int i = 0; i < 3; ++i) su.drag[i] = sc.extras.drag[i];
    if (sc.extras.rigid_body) {
      const RigidState r0 = rigid_from_state(cfg.initial_state, su.w0);
      for (int i = 0; i < 4; ++i) su.q0[i] = r0[6 + i];
      for (int i = 0; i < 3; ++i) su.om0[i] = r0[10 + i];
    }
    for (int i = 0; i < 12; ++i) {
      su.delay[i] = sc.sensors.timing(i).delay_steps;
      su.bias[i] = sc.sensors.bias[i];
      su.noise_std[i] = sc.sensors.noise_std[i];
    }
  }
  return su;
}

// What the lanes of one kernel call share: the run's length and the loop's structure.
// Rows whose runs differ in it fly in separate calls.
using Shape = std::tuple<bool, bool, bool, bool, bool, bool, bool, long, double, double, double>;

Shape shape_of(const Scenario& sc, const SimConfig& cfg) {
  const bool featured = sc.featured();
  const bool lag = featured && sc.extras.motor_tau > 0.0;
  const bool extended = featured && (lag || !sc.extras.drag.isZero(0.0));
  const bool rigid = featured && sc.extras.rigid_body;
  const bool sensing = featured && !sc.sensors.ideal();
  return {featured, lag, extended, rigid, sensing, std::isfinite(sc.max_rotor_speed),
          cfg.exact_position_rates, step_count(cfg), cfg.dt, cfg.position_error_bound,
          cfg.yaw_error_bound};
}

void set_shape(Job& job, const Shape& s) {
  std::tie(job.featured, job.lag, job.extended, job.rigid, job.sensing, job.limited,
           job.exact_rates, job.n, job.dt, job.pos_bound, job.yaw_bound) = s;
}

// The rows of one kernel call and their setups: each setup's tables made when its first
// row starts and let go when its last row has flown (a batch of many runs never holds
// more than its lanes' tables). Kernels on several threads share it (Job::claim): the
// callbacks that change it, and every table's extend, take `lock`.
struct Rows {
  const Job* job = nullptr;
  std::mutex lock;
  std::atomic<long> next{0};       // the next row to claim
  std::atomic<bool> failed{false};  // a law failed: no row is claimed after it
  std::vector<batch::Setup> setups;
  std::vector<const RowRun*> runs;      // per setup
  std::vector<long> setup_of, left;     // per row; per setup: rows not yet flown
  std::vector<std::unique_ptr<Tables>> tables;
  std::map<const Reference*, std::weak_ptr<RefTable>> ref_tables;  // shared while in use
  std::map<double, std::weak_ptr<WaveTable>> waves;                 // by frequency
  // The paper disturbance's draws by seed, kept while rows of the seed are left to fly
  // (a map's rows of one seed rarely overlap in the lanes), up to kKeptDraws tables and
  // kDrawBytes in all; past that, shared only while in use (and drawn again after).
  struct Draws {
    std::weak_ptr<DrawTable> shared;
    std::shared_ptr<DrawTable> kept;
    long left = 0;  // rows of the seed not yet flown
  };
  static constexpr std::size_t kDrawBytes = std::size_t{64} << 20;
  static constexpr long kKeptDraws = 64;
  std::map<std::uint64_t, Draws> draws;
  std::size_t kept_bytes = 0;
  long kept_count = 0;

  static bool drawn(const Job& job, const Scenario& sc) {
    return !job.featured && sc.dist_amplitude != 0.0;
  }

  static long claim(void* self) {
    Rows& r = *static_cast<Rows*>(self);
    if (r.failed.load()) return -1;
    const long c = r.next.fetch_add(1);
    return c < r.job->count ? c : -1;
  }

  static const batch::Setup* setup(void* self, long row, long* id) {
    Rows& r = *static_cast<Rows*>(self);
    std::lock_guard<std::mutex> hold(r.lock);
    const long s = *id = r.setup_of[row];
    if (!r.tables[s]) {
      const RowRun& run = *r.runs[s];
      std::weak_ptr<RefTable>& shared = r.ref_tables[run.reference];
      std::shared_ptr<RefTable> ref = shared.lock();
      if (!ref) shared = ref = std::make_shared<RefTable>(r.job->n, r.job->dt, *run.reference);
      std::shared_ptr<WaveTable> wave;
      std::shared_ptr<DrawTable> draw;
      const Scenario& sc = *run.scenario;
      if (drawn(*r.job, sc)) {
        std::weak_ptr<WaveTable>& w = r.waves[sc.dist_frequency];
        wave = w.lock();
        if (!wave) w = wave = std::make_shared<WaveTable>(r.job->n, r.job->dt, sc.dist_frequency);
        Draws& d = r.draws[sc.seed];
        draw = d.shared.lock();
        if (!draw) {
          d.shared = draw = std::make_shared<DrawTable>(r.job->n, sc);
          const std::size_t b = DrawTable::bytes(r.job->n);
          if (d.left > 1 && r.kept_count < kKeptDraws && r.kept_bytes + b <= kDrawBytes) {
            d.kept = draw;
            r.kept_bytes += b;
            ++r.kept_count;
          }
        }
      }
      r.tables[s] = std::make_unique<Tables>(r.setups[s], *r.job, sc, *run.config,
                                             *run.reference, std::move(ref), std::move(wave),
                                             std::move(draw), &r.lock);
    }
    return &r.setups[s];
  }
  static bool done(void* self, long row) {
    Rows& r = *static_cast<Rows*>(self);
    std::lock_guard<std::mutex> hold(r.lock);
    const long s = r.setup_of[row];
    const Scenario& sc = *r.runs[s]->scenario;
    if (drawn(*r.job, sc)) {
      Draws& d = r.draws[sc.seed];
      if (--d.left == 0 && d.kept) {
        d.kept.reset();
        r.kept_bytes -= DrawTable::bytes(r.job->n);
        --r.kept_count;
      }
    }
    if (--r.left[s] > 0) return false;
    r.tables[s].reset();
    return true;
  }

  // Law::kByLane (job.hpp's ByLane): row j's law is ctrls[row_ids[j]]; the first error a
  // law raised is kept, to be rethrown once the kernel has returned.
  const Controller* const* ctrls = nullptr;
  std::vector<std::size_t> row_ids;
  std::exception_ptr error;

  // Keep the first error (a law's, or a kernel thread's); no row is claimed after it.
  void fail(std::exception_ptr e) {
    std::lock_guard<std::mutex> hold(lock);
    if (!error) error = std::move(e);
    failed = true;
  }

  static void* start(void* self, long row) {
    Rows& r = *static_cast<Rows*>(self);
    const RowRun& run = *r.runs[r.setup_of[row]];
    try {
      return r.ctrls[r.row_ids[row]]->start(control_context(*run.scenario, *run.config)).release();
    } catch (...) {
      r.fail(std::current_exception());
      return nullptr;
    }
  }
  // ControlInput from job.hpp's layout; ControlOutput into it.
  static bool step(void* self, void* run, const double* in, double* out) {
    State s;
    for (int i = 0; i < 12; ++i) s[i] = in[1 + i];
    ReferenceSample ref;
    for (int i = 0; i < 3; ++i) {
      ref.pos[i] = in[13 + i];
      ref.vel[i] = in[16 + i];
      ref.acc[i] = in[19 + i];
    }
    ref.psi = in[22];
    ref.dpsi = in[23];
    ref.ddpsi = in[24];
    const std::array<double, 4> w_prev = {in[26], in[27], in[28], in[29]};
    const AngleTrig trig{in[30], in[31], in[32], in[33], in[34], in[35]};  // AngleTrig::of(s)
    try {
      const ControlOutput u = static_cast<ControlRun*>(run)->step(
          ControlInput{in[0], s, trig, ref, in[25], w_prev});
      for (int i = 0; i < 4; ++i) out[i] = u.U[i];
      out[4] = u.phi_d;
      out[5] = u.theta_d;
      return true;
    } catch (...) {
      static_cast<Rows*>(self)->fail(std::current_exception());
      return false;
    }
  }
  static void stop(void*, void* run) { delete static_cast<ControlRun*>(run); }
};

SimSummary summary_of(const LaneResult& r, const SimConfig& cfg) {
  const double bound = stable_itse_bound(cfg.duration, cfg.position_error_bound,
                                         cfg.outer.tilt_limit, cfg.yaw_error_bound);
  SimSummary s;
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
  return s;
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

namespace {

// The job's rows flown by up to `threads` kernels at once, each on a thread of its own
// (this one among them), taking their rows from one queue (Job::claim), so that no
// kernel's lanes idle while another's have rows left; no more kernels than the rows fill
// with `lanes` each. A kernel thread's exception is kept in ctx, as a law's is.
void fly(KernelFn run, Job& job, Rows& ctx, int threads, int lanes) {
  const long fills = (job.count + lanes - 1) / std::max(lanes, 1);
  const int n = static_cast<int>(std::min<long>(std::max(threads, 1), fills));
  if (n <= 1) {
    run(job);
    return;
  }
  job.claim = &Rows::claim;
  auto kernel = [&] {
    try {
      run(job);
    } catch (...) {
      ctx.fail(std::current_exception());
    }
  };
  std::vector<std::thread> others;
  try {
    for (int t = 1; t < n; ++t) others.emplace_back(kernel);
  } catch (const std::system_error&) {
    // no thread to be had: the kernels started (and this one) fly every row
  }
  kernel();
  for (std::thread& t : others) t.join();
}

// ctrls (Law::kByLane): each row's law, and gains null; else the rows' gains of `name`.
std::vector<SimSummary> rows_on(KernelFn run, Law law, const std::string& name,
                                const double* gains, const Controller* const* ctrls,
                                std::size_t count, const std::vector<RowRun>& runs,
                                const std::size_t* run_of, const double* thresholds,
                                int threads) {
  for (std::size_t i = 0; i < count; ++i)
    if (run_of[i] >= runs.size()) throw std::invalid_argument("simulate_rows: no such run");
  std::vector<Shape> shapes;
  for (const RowRun& r : runs) {
    validate(*r.config);
    validate(*r.scenario);
    shapes.push_back(shape_of(*r.scenario, *r.config));
  }
  // The rows by shape, each group in row order.
  std::map<Shape, std::vector<std::size_t>> groups;
  for (std::size_t i = 0; i < count; ++i) groups[shapes[run_of[i]]].push_back(i);

  const std::size_t np = ctrls ? 0 : param_spec(name).size();
  if (np > batch::kMaxGains)
    throw std::invalid_argument("simulate_rows: '" + name + "' takes " + std::to_string(np) +
                                " gains; a batched law takes at most " +
                                std::to_string(batch::kMaxGains));
  std::vector<SimSummary> out(count);
  for (const auto& [shape, rows] : groups) {
    Job job;
    job.law = law;
    job.n_params = np;
    job.per_axis = !ctrls && param_spec(name).uniform() ? np / 6 : 0;
    set_shape(job, shape);
    Rows ctx;
    ctx.job = &job;
    if (ctrls) {
      ctx.ctrls = ctrls;
      ctx.row_ids = rows;
      job.by_lane = {&Rows::start, &Rows::step, &Rows::stop, &ctx};
    }
    std::map<std::size_t, long> local;  // run -> setup id
    std::vector<double> g, limits, consts;
    g.reserve(rows.size() * np);
    for (std::size_t i : rows) {
      const auto [it, fresh] = local.emplace(run_of[i], static_cast<long>(ctx.setups.size()));
      if (fresh) {
        const RowRun& run = runs[run_of[i]];
        ctx.setups.push_back(make_setup(*run.scenario, *run.config));
        ctx.runs.push_back(&run);
        ctx.left.push_back(0);
        if (job.sensing)
          job.max_delay = std::max(job.max_delay, run.scenario->sensors.max_delay());
      }
      ctx.setup_of.push_back(it->second);
      ++ctx.left[it->second];
      const RowRun& run = runs[run_of[i]];
      if (Rows::drawn(job, *run.scenario)) ++ctx.draws[run.scenario->seed].left;
      const std::vector<double> c =
          ctrls ? std::vector<double>{}
                : batch::lane_constants(name, gains + i * np, np, run.config->params,
                                        run.config->dt);
      if (!ctrls) g.insert(g.end(), gains + i * np, gains + (i + 1) * np);
      if (consts.empty() && !c.empty()) job.n_consts = c.size();
      if (c.size() != job.n_consts)
        throw std::logic_error("simulate_rows: '" + name + "' has lane constants of two sizes");
      consts.insert(consts.end(), c.begin(), c.end());
      limits.push_back(thresholds ? thresholds[i] : runs[run_of[i]].config->itse_threshold);
    }
    ctx.tables.resize(ctx.setups.size());
    std::vector<LaneResult> results(rows.size());
    job.count = static_cast<long>(rows.size());
    job.gains = g.data();
    job.consts = consts.empty() ? nullptr : consts.data();
    job.thresholds = limits.data();
    job.out = results.data();
    job.setups = static_cast<long>(ctx.setups.size());
    job.setup = &Rows::setup;
    job.done = &Rows::done;
    job.context = &ctx;
    fly(run, job, ctx, threads, simd_lanes());
    if (ctx.error) std::rethrow_exception(ctx.error);
    for (std::size_t j = 0; j < rows.size(); ++j)
      out[rows[j]] = summary_of(results[j], *runs[run_of[rows[j]]].config);
  }
  return out;
}

}  // namespace

std::vector<SimSummary> simulate_rows(const std::string& name, const double* gains,
                                      std::size_t count, const std::vector<RowRun>& runs,
                                      const std::size_t* run_of, const double* thresholds,
                                      int threads) {
  const auto law = laws().find(name);
  if (law == laws().end())
    throw std::invalid_argument("simulate_rows: '" + name + "' has no batched kernel");
  const Target* target = current();
  if (!target) throw std::invalid_argument("simulate_rows: the batched engine is off (scalar)");
  return rows_on(target->run, law->second, name, gains, nullptr, count, runs, run_of,
                 thresholds, threads);
}

std::vector<SimSummary> simulate_rows_by_lane(const Controller* const* ctrls, std::size_t count,
                                              const std::vector<RowRun>& runs,
                                              const std::size_t* run_of,
                                              const double* thresholds, int threads) {
  const Target* target = current();
  if (!target)
    throw std::invalid_argument("simulate_rows_by_lane: the batched engine is off (scalar)");
  for (std::size_t i = 0; i < count; ++i)
    if (!ctrls[i]) throw std::invalid_argument("simulate_rows_by_lane: no law for a row");
  return rows_on(target->run, Law::kByLane, "", nullptr, ctrls, count, runs, run_of,
                 thresholds, threads);
}

std::vector<SimSummary> simulate_rows_with(KernelFn run, const std::string& name,
                                           const double* gains, std::size_t count,
                                           const std::vector<RowRun>& runs,
                                           const std::size_t* run_of, const double* thresholds,
                                           int threads) {
  if (!run) throw std::invalid_argument("simulate_rows_with: no kernel");
  return rows_on(run, Law{}, name, gains, nullptr, count, runs, run_of, thresholds, threads);
}

std::vector<SimSummary> simulate_batch(const std::string& name, const double* gains,
                                       std::size_t count, const Scenario& sc,
                                       const SimConfig& cfg, const Reference& ref,
                                       const double* thresholds) {
  if (!batch_supported(name))
    throw std::invalid_argument("simulate_batch: '" + name + "' has no batched kernel");
  if (!current()) throw std::invalid_argument("simulate_batch: the batched engine is off (scalar)");
  const std::vector<RowRun> runs = {{&sc, &cfg, &ref}};
  const std::vector<std::size_t> run_of(count, 0);
  return simulate_rows(name, gains, count, runs, run_of.data(), thresholds);
}

}  // namespace quadbench
