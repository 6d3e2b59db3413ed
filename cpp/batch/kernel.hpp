// The batched closed loop: W candidates (the vector width in doubles) stepped in
// lockstep, one per SIMD lane, through the reference, the law, the outer loop, the
// mixing, the ITSE, the effort and RK4 - the scalar engine's run_loop (simulator.cpp)
// written once for xsimd::batch<double, Arch>. Every expression keeps the scalar
// engine's order of operations, and the scalar engine computes the transcendental
// functions as one lane of these (model/kmath.hpp), with the same reciprocal products
// and clamps: the two engines agree bit for bit. A change of arithmetic here must be
// made there too (tests/python/test_batched.py and test_rigid_batched.py fail otherwise).
// Its parts: the lanes' fields (kernel_fields.hpp), the laws (one file each in lanes/, with
// what they see of the kernel in kernel_law_io.hpp; the list in lanes/list.hpp), the
// paper's plant and the mixing (kernel_plant.hpp), the rigid-body plant
// (kernel_rigid.hpp) and the vector numerics they share (kernel_math.hpp).
//
// A lane whose run ends (diverged, abandoned, done) is refilled at once with the next
// candidate, which starts at its own step 0: lanes run at different steps, so the
// reference and the disturbance are read from tables by each lane's step. Each row has
// its own setup (scenario and seed: the plant's and the laws' constants, the tables;
// job.hpp), held per lane, so rows of different scenarios and seeds share the vectors.
//
// Included only by kernel_*.cpp, each compiled for one instruction set. Everything
// here has internal linkage, so no two targets' copies of a function can be merged.
#pragma once

#include <xsimd/xsimd.hpp>

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "batch/job.hpp"
#include "batch/kernel_fields.hpp"
#include "batch/kernel_law_io.hpp"
#include "batch/kernel_lanes.hpp"
#include "batch/kernel_math.hpp"
#include "batch/kernel_plant.hpp"
#include "batch/kernel_rigid.hpp"

namespace quadbench::batch {
namespace {

constexpr double kHalfPi = 1.5707963267948966;

// Law::kByLane's lane "law": no fields and no vector code of its own; Lanes steps each
// lane's scalar run (Job::by_lane) and vectorises the rest of the loop.
template <class Arch>
struct ByLaneLaw {
  enum : int { kCount = 0 };
  static void init(const LawInit&) {}
};

// The lanes of one law (a lane law of lanes/list.hpp).
template <class Arch, class LaneLaw>
class Lanes : LaneFields<Arch> {
  using Base = LaneFields<Arch>;
  using V = typename Base::V;
  using M = typename Base::M;
  using I = xsimd::batch<std::int64_t, Arch>;
  using Trig = batch::Trig<V>;
  using Input = batch::Input<V>;
  using Ref = batch::Ref<V>;
  using Out = LawOut<V>;
  using Base::f_;
  using Base::j_;
  using Base::ld;
  using Base::st;
  static constexpr int W = Base::W;
  static constexpr bool kByLane = std::is_same_v<LaneLaw, ByLaneLaw<Arch>>;
  static_assert(LaneLaw::kCount <= kLawFields, "a lane law has at most kLawFields fields");

 public:
  explicit Lanes(const Job& job) : Base(job) {}

  void run() {
    if (j_.count <= 0) return;
    ring_size_ = j_.sensing ? j_.max_delay + 1 : 0;
    ring_ = ring_size_ ? new double[static_cast<std::size_t>(ring_size_) * 12 * W] : nullptr;
    ready_ = new long[static_cast<std::size_t>(j_.setups)]();
    for (int l = 0; l < W; ++l) cand_[l] = -1;  // a lane parks by a filled one, not these
    for (int l = 0; l < W; ++l) {
      const long c = claim();
      if (c >= 0)
        fill(l, c);
      else
        park(l);
    }
    while (live() > 0 && !failed_) step();
    for (int l = 0; l < W; ++l) release(l);  // a failed job's runs still in flight
    delete[] ring_;
    delete[] ready_;
  }

 private:
  // ---- lane bookkeeping -------------------------------------------------------

  int live() const {
    int n = 0;
    for (int l = 0; l < W; ++l) n += cand_[l] >= 0;
    return n;
  }

  // The next row this kernel flies (Job::claim when kernels share the job), or -1.
  long claim() {
    if (j_.claim) return j_.claim(j_.context);
    return next_ < j_.count ? next_++ : -1;
  }

  // Whether a live lane flies setup id (whose tables are then held).
  bool flying(long id) const {
    for (int l = 0; l < W; ++l)
      if (cand_[l] >= 0 && sid_[l] == id) return true;
    return false;
  }

  // Lane l starts candidate c at rest, as the scalar loop starts a run, with its setup's
  // constants and tables.
  void fill(int l, long c) {
    for (int f = 0; f < kFields; ++f) f_[f][l] = 0.0;
    cand_[l] = c;
    k_[l] = 0;
    const Setup& su = *(lane_[l] = j_.setup(j_.context, c, &sid_[l]));
    for (int i = 0; i < 12; ++i) f_[kS + i][l] = su.s0[i];
    for (int i = 0; i < 4; ++i) f_[kRotor + i][l] = f_[kWPrev + i][l] = su.w0;
    if (j_.rigid) {
      for (int i = 0; i < 4; ++i) f_[kQuat + i][l] = su.q0[i];
      for (int i = 0; i < 3; ++i) f_[kOmega + i][l] = su.om0[i];
    }
    double v[kPlantCount > kModelCount ? kPlantCount : kModelCount];
    plant_values(su, v);
    for (int i = 0; i < kPlantCount; ++i) f_[kPlant + i][l] = v[i];
    model_values(su, v);
    for (int i = 0; i < kModelCount; ++i) f_[kModel + i][l] = v[i];
    f_[kThreshold][l] = j_.thresholds[c];
    const double* g = j_.gains + c * j_.n_params;
    for (std::size_t i = 0; i < j_.n_params; ++i) f_[kGain + i][l] = g[i];
    const double* consts = j_.n_consts ? j_.consts + c * j_.n_consts : nullptr;
    LaneLaw::init(LawInit{g, consts, j_.per_axis, j_.dt, su.corner_scale, &su, &f_[kLaw][l], W});
    if constexpr (kByLane) {
      runs_[l] = j_.by_lane.start(j_.by_lane.context, c);
      if (!runs_[l]) failed_ = true;
    }
  }

  // Lane l's scalar run (Law::kByLane), if it has one, is over.
  void release(int l) {
    if constexpr (kByLane) {
      if (runs_[l]) j_.by_lane.stop(j_.by_lane.context, runs_[l]);
      runs_[l] = nullptr;
    }
  }

  // A lane with no candidate left mirrors a live one, so that it never feeds the
  // vector functions a value no live lane has.
  // (GCC 12 at -O2 sees cand_[l] past the end after unrolling the search with W = 2, which
  // the guard rules out: a known false positive of -Warray-bounds.)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Warray-bounds"
  void park(int l) {
    if (l < 0 || l >= W) return;
    release(l);  // (it has none: its run ended first)
    int src = -1;
    for (int m = 0; m < W; ++m)
      if (m != l && cand_[m] >= 0) src = m;
    cand_[l] = -1;
    if (src < 0) return;
    for (int f = 0; f < kFields; ++f) f_[f][l] = f_[f][src];
    k_[l] = k_[src];
    lane_[l] = lane_[src];
    sid_[l] = sid_[src];
    for (long r = 0; r < ring_size_ * 12; ++r) ring_[r * W + l] = ring_[r * W + src];
  }
#pragma GCC diagnostic pop

  // Lane l's run is over: record it (if it is a candidate's) and refill the lane. A parked
  // lane then mirrors a live lane's setup: a setup no live lane of this kernel flies may
  // have its tables let go (by done(), here or in another kernel of the job).
  void end(int l, int status, int reason, double t_end, long steps) {
    if (cand_[l] >= 0) {
      LaneResult& r = j_.out[cand_[l]];
      r.itse = f_[kItse][l];
      r.status = status;
      r.reason = reason;
      r.t_end = t_end;
      r.steps = steps;
      r.peak_thrust = f_[kPeakThrust][l];
      r.peak_rotor_speed = f_[kPeakSpeed][l];
      r.thrust_dev_sq = f_[kDevSq][l];
      r.rotor_energy = f_[kEnergy][l];
      if (j_.done) j_.done(j_.context, cand_[l]);
    }
    release(l);
    const long c = claim();
    if (c >= 0)
      fill(l, c);
    else
      park(l);
    for (int m = 0; m < W; ++m)
      if (cand_[m] < 0 && !flying(sid_[m])) park(m);
  }

  // The scalar engine's divergence() for lane l, with the reference at row k.
  int divergence(int l, long k) const {
    const double* r = lane_[l]->ref + k * kRefCols;
    double s[12];
    for (int i = 0; i < 12; ++i) s[i] = f_[kS + i][l];
    for (double v : s)
      if (!std::isfinite(v)) return kNotFinite;
    if (std::abs(s[3]) >= kHalfPi) return kPhi;
    if (std::abs(s[4]) >= kHalfPi) return kTheta;
    const double ex = r[kPos] - s[0], ey = r[kPos + 1] - s[1], ez = r[kPos + 2] - s[2];
    const double pos_err = std::sqrt(ex * ex + ey * ey + ez * ez);
    if (!(pos_err <= j_.pos_bound)) return kPosition;
    if (!(std::abs(r[kPsi] - s[5]) <= j_.yaw_bound)) return kYaw;
    return kNone;
  }

  // Column c of the reference table (ref) or of the disturbance's (0 where a lane's setup
  // has none) at each lane's step: broadcast or gathered from one table, else lane by lane.
  V gather(bool ref, int c) const {
    const int cols = ref ? kRefCols : 6;
    if (ref ? ref_same_ : same_) {
      const double* table = ref ? lane_[0]->ref : lane_[0]->dist;
      if (!table) return V(0.0);
      if (synced_) return V(table[k_[0] * cols + c]);
      return V::gather(table + c, I::load_aligned(ref ? ref_row_ : dist_row_));
    }
    alignas(64) double v[W];
    for (int l = 0; l < W; ++l) {
      const double* table = ref ? lane_[l]->ref : lane_[l]->dist;
      v[l] = table ? table[k_[l] * cols + c] : 0.0;
    }
    return V::load_aligned(v);
  }

  // The paper's disturbance at each lane's step (Disturbance::sample: the amplitude times
  // sin(frequency t), times r), from its setup's shared tables; 0 where it has none.
  void paper_disturbance(V* d) const {
    alignas(64) double a[W], r[3][W];
    for (int l = 0; l < W; ++l) {
      const Setup& su = *lane_[l];
      const long k = k_[l];
      const double* row = su.draws ? su.draws + k * 3 : nullptr;
      a[l] = row ? su.dist_amplitude * su.wave[k] : 0.0;
      for (int i = 0; i < 3; ++i) r[i][l] = row ? row[i] : 0.0;
    }
    const V amp = V::load_aligned(a);
    for (int i = 0; i < 3; ++i) d[i] = amp * V::load_aligned(r[i]);
  }

  // ---- one step of every lane ------------------------------------------------

  void sense(V* seen) {
    if (synced_ && same_) {  // every lane at step k of one setup: the same slots and events
      const Setup& su = *lane_[0];
      const long k = k_[0];
      double* slot = ring_ + (k % ring_size_) * 12 * W;
      for (int i = 0; i < 12; ++i) ld(kS + i).store_unaligned(slot + i * W);
      for (int i = 0; i < 12; ++i) {
        if (!su.event[k * 12 + i]) continue;
        const long src = k == 0 ? 0 : k - su.delay[i];
        V v = V::load_unaligned(ring_ + (src % ring_size_) * 12 * W + i * W) + V(su.bias[i]);
        if (su.noise_std[i] > 0.0) v = v + V(su.noise[k * 12 + i]);
        st(kHeld + i, v);
      }
      for (int i = 0; i < 12; ++i) seen[i] = ld(kHeld + i);
      return;
    }
    for (int l = 0; l < W; ++l) {
      const Setup& su = *lane_[l];
      const long k = k_[l];
      double* slot = ring_ + (k % ring_size_) * 12 * W;
      for (int i = 0; i < 12; ++i) slot[i * W + l] = f_[kS + i][l];
      for (int i = 0; i < 12; ++i) {
        if (!su.event[k * 12 + i]) continue;
        const long src = k == 0 ? 0 : k - su.delay[i];
        double v = ring_[(src % ring_size_) * 12 * W + i * W + l] + su.bias[i];
        if (su.noise_std[i] > 0.0) v += su.noise[k * 12 + i];
        f_[kHeld + i][l] = v;
      }
    }
    for (int i = 0; i < 12; ++i) seen[i] = ld(kHeld + i);
  }

  // The tables' rows up to every lane's step.
  void extend() {
    for (int l = 0; l < W; ++l) {
      long& ready = ready_[sid_[l]];
      if (k_[l] >= ready) ready = lane_[l]->extend(lane_[l]->tables, k_[l]);
    }
  }

  void step() {
    extend();  // the end check reads row n
    // Lanes whose run reached t = duration: the last state must be a valid flight too.
    for (int l = 0; l < W; ++l) {
      if (k_[l] < j_.n || cand_[l] < 0) continue;
      const double T = static_cast<double>(j_.n) * j_.dt;
      const int why = divergence(l, j_.n);
      end(l, why == kNone ? 0 : 1, why, T, j_.n);
    }
    if (live() == 0) return;
    for (int l = 0; l < W; ++l)  // parked lanes mirror live ones, all before step n now
      if (cand_[l] < 0 && k_[l] >= j_.n) park(l);
    extend();  // the refilled lanes' rows

    synced_ = same_ = ref_same_ = true;
    for (int l = 1; l < W; ++l) {
      synced_ = synced_ && k_[l] == k_[0];
      same_ = same_ && sid_[l] == sid_[0];
      ref_same_ = ref_same_ && lane_[l]->ref == lane_[0]->ref;
    }
    if (!synced_)
      for (int l = 0; l < W; ++l) {
        ref_row_[l] = k_[l] * kRefCols;
        dist_row_[l] = k_[l] * 6;
      }
    V s[12];
    for (int i = 0; i < 12; ++i) s[i] = ld(kS + i);
    const V kd = ld(kStep);
    const V t = kd * V(j_.dt);
    Ref r;
    for (int i = 0; i < 3; ++i) {
      r.pos[i] = gather(true, kPos + i);
      r.vel[i] = gather(true, kVel + i);
      r.acc[i] = gather(true, kAcc + i);
    }
    r.psi = gather(true, kPsi);
    r.dpsi = gather(true, kDpsi);
    r.ddpsi = gather(true, kDdpsi);
    r.spsi = gather(true, kSinPsi);
    r.cpsi = gather(true, kCosPsi);

    V e[6];
    e[0] = r.pos[0] - s[0];
    e[1] = r.pos[1] - s[1];
    e[2] = r.pos[2] - s[2];
    e[5] = r.psi - s[5];
    const V pos_err = xsimd::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    // A sum of the states is finite only if every state is (or it overflowed: then the
    // lane by lane check below finds nothing and the step goes on).
    V sum = s[0];
    for (int i = 1; i < 12; ++i) sum = sum + s[i];
    const M fine = xsimd::abs(s[3]) < V(kHalfPi) && xsimd::abs(s[4]) < V(kHalfPi) &&
                   pos_err <= V(j_.pos_bound) && xsimd::abs(e[5]) <= V(j_.yaw_bound) &&
                   xsimd::isfinite(sum);
    if (!xsimd::all(fine)) {
      bool ended = false;
      for (int l = 0; l < W; ++l) {
        if (cand_[l] < 0) {  // a parked lane's setup may be gone once no lane is live
          if (live() > 0 && divergence(l, k_[l]) != kNone) park(l);
          continue;
        }
        const int why = divergence(l, k_[l]);
        if (why == kNone) continue;
        end(l, 1, why, static_cast<double>(k_[l]) * j_.dt, k_[l]);
        ended = true;
      }
      if (ended) return;  // the refilled lanes start over with the rest
    }

    // The lanes' constants (their setups').
    this->load(pc_);
    this->load(mc_);
    const PlantConsts<V>& pc = pc_;
    const PaperPlant<V> plant(j_, pc);
    const M first = kd == V(0.0);
    // The true state's trigonometry: for the laws (unless they see the sensors' view) and
    // the paper plant's RK4 (unless it is the extended or rigid plant, which take their own).
    // (Built in place: a copy of these vectors costs as much as a few of their products.)
    const bool sensing = j_.featured && j_.sensing;
    Trig trig, seen_own;
    if (!sensing || !(j_.rigid || j_.extended)) trig_into(s, trig);
    V wr_prev = ld(kWrPrev);
    V seen_buf[12];
    if (sensing) sense(seen_buf);
    const V* seen = sensing ? seen_buf : s;
    if (j_.featured && j_.lag) wr_prev = -ld(kRotor) + ld(kRotor + 1) - ld(kRotor + 2) + ld(kRotor + 3);
    if (sensing) trig_into(seen, seen_own);
    const Trig& seen_trig = sensing ? seen_own : trig;
    V w_prev[4];
    for (int i = 0; i < 4; ++i) w_prev[i] = ld((j_.featured && j_.lag ? kRotor : kWPrev) + i);
    Out u;
    if constexpr (kByLane) {
      if (!by_lane(t, seen, seen_trig, r, wr_prev, w_prev, u)) return;
    } else {
      LawIO<Arch> io(f_, j_.per_axis);
      u = LaneLaw::step(io, LawIn<V, M>{seen, seen_trig, r, wr_prev, w_prev, first, mc_, j_});
    }
    e[3] = u.phi_d - s[3];
    e[4] = u.theta_d - s[4];

    Input in;
    for (int i = 0; i < 4; ++i) in.U[i] = u.U[i];
    V w[4];
    plant.rotors(in.U, w);
    in.wr = -w[0] + w[1] - w[2] + w[3];
    st(kWrPrev, in.wr);
    for (int i = 0; i < 4; ++i) st(kWPrev + i, w[i]);
    V wind[3] = {V(0.0), V(0.0), V(0.0)};
    V w_cmd[4] = {w[0], w[1], w[2], w[3]};
    if (!j_.featured) {
      paper_disturbance(in.dist);
    } else {
      for (int i = 0; i < 3; ++i) in.dist[i] = gather(false, i);
      for (int i = 0; i < 3; ++i) wind[i] = gather(false, 3 + i);
      if (j_.lag) {
        V w2[4];
        for (int i = 0; i < 4; ++i) {
          w[i] = ld(kRotor + i);
          w2[i] = w[i] * w[i];
        }
        plant.inputs_from(w2, in.U);
      }
    }

    // itse_term and Effort::add (cost.hpp, simulator.hpp).
    V sq(0.0);
    for (int i = 0; i < 6; ++i) sq = sq + e[i] * e[i];
    const V itse = ld(kItse) + t * sq * V(j_.dt);
    st(kItse, itse);
    const V u1 = in.U[0];
    const V peak_t = ld(kPeakThrust);
    st(kPeakThrust, xsimd::select(u1 > peak_t, u1, peak_t));
    V peak_w = ld(kPeakSpeed), cubes(0.0);
    for (int i = 0; i < 4; ++i) {
      peak_w = xsimd::select(w[i] > peak_w, w[i], peak_w);
      cubes = cubes + w[i] * w[i] * w[i];
    }
    st(kPeakSpeed, peak_w);
    const V dev = u1 - pc.hover;
    st(kDevSq, ld(kDevSq) + dev * dev);
    st(kEnergy, ld(kEnergy) + pc.km * cubes * V(j_.dt));
    const M over = itse > ld(kThreshold);

    if (j_.featured && j_.rigid) {
      V x[kRigidStates];
      for (int i = 0; i < 3; ++i) {
        x[i] = s[i];
        x[3 + i] = s[6 + i];
        x[10 + i] = ld(kOmega + i);
      }
      for (int i = 0; i < 4; ++i) {
        x[6 + i] = ld(kQuat + i);
        x[13 + i] = j_.lag ? ld(kRotor + i) : w_cmd[i];
      }
      RigidPlant<V>(j_, pc).step(x, in.U, in.wr, in.dist, wind, w_cmd);
      V next[12];
      RigidPlant<V>::euler(x, s[5], next);
      for (int i = 0; i < 12; ++i) st(kS + i, next[i]);
      for (int i = 0; i < 4; ++i) {
        st(kQuat + i, x[6 + i]);
        st(kRotor + i, x[13 + i]);
      }
      for (int i = 0; i < 3; ++i) st(kOmega + i, x[10 + i]);
    } else if (j_.featured && j_.extended) {
      V x[16];
      for (int i = 0; i < 12; ++i) x[i] = s[i];
      for (int i = 0; i < 4; ++i) x[12 + i] = j_.lag ? ld(kRotor + i) : w_cmd[i];
      plant.rk4_ext(x, in, w_cmd, wind);
      for (int i = 0; i < 16; ++i) st(kS + i, x[i]);
    } else {
      plant.rk4_plant(s, trig, in);
      for (int i = 0; i < 12; ++i) st(kS + i, s[i]);
    }
    st(kStep, kd + V(1.0));
    for (int l = 0; l < W; ++l) ++k_[l];

    if (xsimd::any(over)) {
      alignas(64) double o[W];
      xsimd::select(over, V(1.0), V(0.0)).store_aligned(o);
      for (int l = 0; l < W; ++l)
        if (o[l] != 0.0) end(l, 2, Reason::kThreshold, static_cast<double>(k_[l] - 1) * j_.dt, k_[l]);
    }
  }

  // Law::kByLane: each live lane's scalar run, stepped on that lane's inputs as the scalar
  // engine steps it (ControlInput's fields, in Job::by_lane's order); a parked lane takes a
  // live lane's output, as it mirrors one. False: a run failed (the job stops).
  bool by_lane(const V& t, const V* seen, const Trig& trig, const Ref& r, const V& wr_prev,
               const V* w_prev, Out& u) {
    if (failed_) return false;  // a refilled lane's start failed
    alignas(64) double in[kByLaneIn][W], out[kByLaneOut][W];
    t.store_aligned(in[0]);
    for (int i = 0; i < 12; ++i) seen[i].store_aligned(in[1 + i]);
    for (int i = 0; i < 3; ++i) {
      r.pos[i].store_aligned(in[13 + i]);
      r.vel[i].store_aligned(in[16 + i]);
      r.acc[i].store_aligned(in[19 + i]);
    }
    r.psi.store_aligned(in[22]);
    r.dpsi.store_aligned(in[23]);
    r.ddpsi.store_aligned(in[24]);
    wr_prev.store_aligned(in[25]);
    for (int i = 0; i < 4; ++i) w_prev[i].store_aligned(in[26 + i]);
    const V* tr[6] = {&trig.sphi, &trig.cphi, &trig.sth, &trig.cth, &trig.spsi, &trig.cpsi};
    for (int i = 0; i < 6; ++i) tr[i]->store_aligned(in[30 + i]);
    int live = -1;
    for (int l = 0; l < W; ++l) {
      if (!runs_[l]) continue;
      double a[kByLaneIn], b[kByLaneOut];
      for (int i = 0; i < kByLaneIn; ++i) a[i] = in[i][l];
      if (!j_.by_lane.step(j_.by_lane.context, runs_[l], a, b)) {
        failed_ = true;
        return false;
      }
      for (int i = 0; i < kByLaneOut; ++i) out[i][l] = b[i];
      live = l;
    }
    if (live < 0) {  // no live lane has a run: cannot happen while one is live
      failed_ = true;
      return false;
    }
    for (int l = 0; l < W; ++l)
      if (!runs_[l])
        for (int i = 0; i < kByLaneOut; ++i) out[i][l] = out[i][live];
    for (int i = 0; i < 4; ++i) u.U[i] = V::load_aligned(out[i]);
    u.phi_d = V::load_aligned(out[4]);
    u.theta_d = V::load_aligned(out[5]);
    return true;
  }

  PlantConsts<V> pc_;          // the lanes' plant constants, loaded for the step
  ModelConsts<V> mc_;          // and the laws' model constants
  const Setup* lane_[W] = {};  // each lane's row's setup
  long sid_[W] = {};           // and its id
  long cand_[W] = {};
  long k_[W] = {};
  long next_ = 0;
  long* ready_ = nullptr;  // per setup: the first step whose table rows are not drawn yet
  bool synced_ = false;  // every lane at the same step: the tables' rows are broadcast
  bool same_ = false;    // every lane on the same setup: its tables' rows are gathered
  bool ref_same_ = false;  // every lane on the same reference table (setups may share one)
  alignas(64) std::int64_t ref_row_[W] = {}, dist_row_[W] = {};  // else gathered from these
  long ring_size_ = 0;
  double* ring_ = nullptr;  // ring_size x 12 x W: the sensors' last true states
  void* runs_[W] = {};      // Law::kByLane: each live lane's scalar run
  bool failed_ = false;     // and whether one failed (Job::by_lane keeps the error)
};

// The batched engine for the job's law (lanes/list.hpp).
template <class Arch>
void run_kernel(const Job& job) {
  switch (job.law) {
#define QUADBENCH_LANE_CASE(e, name, LaneLaw) \
  case Law::e:                                 \
    Lanes<Arch, LaneLaw<Arch>>(job).run();     \
    break;
    QUADBENCH_LANE_LAWS(QUADBENCH_LANE_CASE)
#undef QUADBENCH_LANE_CASE
    case Law::kByLane:
      Lanes<Arch, ByLaneLaw<Arch>>(job).run();
      break;
  }
}

}  // namespace
}  // namespace quadbench::batch
