// What the batched engine's kernels read and write: plain numbers and pointers only,
// so that the per-instruction-set kernels (kernel_*.cpp, each compiled for its own
// target) share no inline code with the rest of the engine (docs/performance.md).
#pragma once

#include <cstddef>

#include "batch/lanes/list.hpp"

namespace quadbench::batch {

// The laws with a batched kernel (lanes/list.hpp).
// kByLane: a law without lane code (mpc, a compiled Python law, a plugin), each lane
// stepping its row's scalar ControlRun through Job::by_lane while the plant and the rest
// of the loop stay vectorised.
enum class Law : int {
#define QUADBENCH_LANE_ENUM(e, name, lane) e,
  QUADBENCH_LANE_LAWS(QUADBENCH_LANE_ENUM)
#undef QUADBENCH_LANE_ENUM
  kByLane,
};

// The scalar law objects of Law::kByLane, reached only through these (batch.cpp holds
// them), so that no law code is compiled into the per-instruction-set kernels.
//   start(context, row): row's ControlRun, at rest (null: it failed; the error is kept)
//   step(context, run, in, out): one control step; in = t, the state seen (12), the
//     reference (12: pos, vel, acc, psi, dpsi, ddpsi), wr_prev, w_prev (4), the seen
//     state's sines and cosines (6, AngleTrig's order: the kernel's equal its); out = U1..U4,
//     phi_d, theta_d; false: the law failed (the error is kept, the job stops)
//   stop(context, run): the run is over
struct ByLane {
  void* (*start)(void* context, long row) = nullptr;
  bool (*step)(void* context, void* run, const double* in, double* out) = nullptr;
  void (*stop)(void* context, void* run) = nullptr;
  void* context = nullptr;
};
constexpr int kByLaneIn = 36, kByLaneOut = 6;

// The most gains a batched law takes (its lanes hold them in fields, kernel_fields.hpp).
constexpr std::size_t kMaxGains = 48;

// Why a lane's run stopped (the scalar engine's reasons, in its order of checks).
enum Reason : int {
  kNone = 0,
  kNotFinite,
  kPhi,
  kTheta,
  kPosition,
  kYaw,
  kThreshold,
};

// The model constants of QuadParams that the loop uses.
struct Consts {
  double g, m, Jxx, Jyy, Jzz, Jr, kt, km, l;
};

struct LaneResult {
  double itse = 0.0;
  int status = 0;  // 0 ok, 1 diverged, 2 abandoned (Status)
  int reason = kNone;
  double t_end = 0.0;
  long steps = 0;
  double peak_thrust = 0.0, peak_rotor_speed = 0.0, thrust_dev_sq = 0.0, rotor_energy = 0.0;
};

// Columns of the reference table, one row per control step k = 0..n (t = k dt).
enum RefCol : int { kPos = 0, kVel = 3, kAcc = 6, kPsi = 9, kDpsi, kDdpsi, kSinPsi, kCosPsi, kRefCols };

// What a lane's run reads that depends on its scenario and seed: the plant's and the laws'
// constants, the initial state and the per-step tables. A Job's rows each name one (a
// batch of one scenario: all the same one).
struct Setup {
  double mass = 5.2;        // the plant's mass
  Consts plant{}, model{};  // the plant's constants, and those the laws assume
  double tilt_limit = 0.0, tan_tilt = 0.0, thrust_floor = 0.0;
  double corner_scale = 1.0;
  double max_rotor_speed = 0.0;
  double s0[12] = {};
  double drag[3] = {};
  double motor_tau = 0.0;
  double w0 = 0.0;  // rotors' initial speed (hover of the plant)
  double q0[4] = {}, om0[3] = {};  // the rigid body's initial attitude and rates
  // Sensors: at step k with event[k][i], component i of the view becomes true
  // state(k - delay[i]) + bias (+ noise[k][i]); held in between.
  long delay[12] = {};
  double bias[12] = {};
  double noise_std[12] = {};
  const double* ref = nullptr;           // (n + 1) x kRefCols
  const double* dist = nullptr;          // n x 6 (acceleration m/s^2, wind m/s), or null: none
  // The paper's disturbance (unfeatured rows), computed by the lanes instead of a dist
  // table: amplitude * wave[k] * draws[3 k + i] (Disturbance::sample), or draws null: none.
  double dist_amplitude = 0.0;
  const double* wave = nullptr;   // n: sin(frequency t_k)
  const double* draws = nullptr;  // n x 3: r, shared by the runs of one seed
  const unsigned char* event = nullptr;  // n x 12
  const double* noise = nullptr;         // n x 12: noise_std * N(0, 1) at event steps
  // The tables' rows are drawn on demand (a run that stops early never pays for the
  // rest): extend(tables, k) makes every row up to step k available and returns the
  // first step not yet drawn. Drawn in order, so each row is what a full draw gives.
  long (*extend)(void* tables, long k) = nullptr;
  void* tables = nullptr;
};

struct Job {
  // The candidates: count rows of n_params gains, and each one's ITSE threshold.
  Law law = Law::kBsc;
  // n_params <= kMaxGains (kernel_fields.hpp); per_axis: gains per axis of a uniform spec, else 0
  std::size_t per_axis = 0, n_params = 0;
  long count = 0;
  const double* gains = nullptr;
  // Per row, n_consts constants of the law's lane (lane_consts.hpp; none for most laws).
  std::size_t n_consts = 0;
  const double* consts = nullptr;
  const double* thresholds = nullptr;
  LaneResult* out = nullptr;

  // The rows' setups: row c flies setup(context, c, &id) (ids 0..setups-1), valid while
  // some row of it is still to fly; done(context, c) once row c has flown, true if that
  // was its setup's last row (whose tables are then gone).
  long setups = 1;
  const Setup* (*setup)(void* context, long row, long* id) = nullptr;
  bool (*done)(void* context, long row) = nullptr;
  void* context = nullptr;
  // Several kernels flying this job at once, one per thread (batch.cpp), take their rows
  // from one queue: claim(context) gives the next row, or -1 once none is left (the
  // callbacks above then run under the context's lock). Null: the kernel flies rows
  // 0..count-1 in order by itself.
  long (*claim)(void* context) = nullptr;

  // What every row shares: the run's length and the loop's structure.
  long n = 0;           // control steps
  double dt = 0.001;
  bool exact_rates = false;
  bool limited = false;
  double pos_bound = 0.0, yaw_bound = 0.0;
  // Scenario features (the scalar engine's featured loop).
  bool featured = false;
  bool lag = false, extended = false;
  // The rigid-body plant (model/rigid_body.hpp): the lanes integrate the quaternion and
  // the body rates beside the position and velocity, and the laws see the 12-state of
  // state_from_rigid.
  bool rigid = false;
  bool sensing = false;
  long max_delay = 0;  // over the rows' setups
  ByLane by_lane;      // Law::kByLane's laws
};

// One kernel per instruction set compiled into this build (batch.cpp picks one).
void run_sse2(const Job& job);
void run_avx2(const Job& job);
void run_avx512(const Job& job);
void run_neon(const Job& job);

}  // namespace quadbench::batch
