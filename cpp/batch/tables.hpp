// The batched engine's per-step tables (batch.cpp): what a run reads that does not
// depend on the candidate, drawn as the scalar loop draws it. Included only by batch.cpp.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>

#include "batch/job.hpp"
#include "sim/random.hpp"
#include "sim/simulator.hpp"

namespace quadbench {
namespace {

using batch::Job;
using batch::Setup;

// A reference's table, one row per step k = 0..n (the last, at t = duration, is the end
// check's), drawn on demand in blocks: shared by the runs that fly the same reference
// (a map's cells and seeds), since it does not depend on the seed.
class RefTable {
 public:
  RefTable(long n, double dt, const Reference& ref) : n_(n), dt_(dt), ref_(ref) {
    rows_.reset(new double[static_cast<std::size_t>(n_ + 1) * batch::kRefCols]);
  }
  const double* rows() const { return rows_.get(); }

  void extend(long upto) {
    for (long k = done_; k <= upto; ++k) row(k);
    done_ = std::max(done_, upto + 1);
  }

 private:
  void row(long k) {
    const ReferenceSample r = ref_.at(static_cast<double>(k) * dt_);
    double* row = rows_.get() + k * batch::kRefCols;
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

  const long n_;
  const double dt_;
  const Reference& ref_;
  long done_ = 0;
  std::unique_ptr<double[]> rows_;
};

// sin(frequency t) at each step (t = k dt), the wave of the paper's disturbance: shared by
// the runs of one frequency, as it depends neither on the seed nor on the amplitude.
class WaveTable {
 public:
  WaveTable(long n, double dt, double frequency)
      : dt_(dt), frequency_(frequency), rows_(new double[static_cast<std::size_t>(n)]) {}
  const double* rows() const { return rows_.get(); }

  void extend(long upto) {
    for (long k = done_; k <= upto; ++k) rows_[k] = std::sin(frequency_ * (static_cast<double>(k) * dt_));
    done_ = std::max(done_, upto + 1);
  }

 private:
  const double dt_, frequency_;
  long done_ = 0;
  std::unique_ptr<double[]> rows_;
};

// The paper disturbance's draws r (Disturbance::uniform, three per step, x y z), drawn on
// demand in blocks: shared by the runs of one seed (a map's cells flown on that seed), as
// they depend on the seed alone, not on the amplitude or the plant.
class DrawTable {
 public:
  DrawTable(long n, const Scenario& sc)
      : draw_(sc), rows_(new double[static_cast<std::size_t>(n) * 3]) {}
  const double* rows() const { return rows_.get(); }

  void extend(long upto) {
    for (long k = done_; k <= upto; ++k)
      for (int i = 0; i < 3; ++i) rows_[k * 3 + i] = draw_.uniform();
    done_ = std::max(done_, upto + 1);
  }

  // Bytes a table of n steps holds (Rows keeps a budget of them alive).
  static std::size_t bytes(long n) { return static_cast<std::size_t>(n) * 3 * sizeof(double); }

 private:
  Disturbance draw_;
  long done_ = 0;
  std::unique_ptr<double[]> rows_;
};

// Everything of a run that does not depend on the candidate, step by step: the
// reference (shared: RefTable), the disturbance and the sensors' noise, drawn exactly as
// the scalar loop draws them (their streams depend only on the scenario's seed), in order
// and only as far as some lane has got (Setup::extend). wave and draws are the paper
// disturbance's shared tables, given for an unfeatured row with a nonzero amplitude
// (batch.cpp's Rows::drawn), both null otherwise.
class Tables {
 public:
  // lock: held by every extend, as kernels on several threads extend the tables (and the
  // shared ones) of the rows they fly.
  Tables(Setup& su, const Job& job, const Scenario& sc, const SimConfig& cfg,
         const Reference& ref, std::shared_ptr<RefTable> ref_table,
         std::shared_ptr<WaveTable> wave, std::shared_ptr<DrawTable> draws, std::mutex* lock)
      : n_(job.n), dt_(cfg.dt), sc_(sc), ref_table_(std::move(ref_table)), wave_(std::move(wave)),
        draws_(std::move(draws)), lock_(lock), noise_stream_(stream_seed(sc.seed, 1)) {
    su.ref = ref_table_->rows();
    if (job.featured) {
      dset_.emplace(featured_disturbances(sc), sc.plant_mass, cfg.dt, sc.seed, &ref);
      if (dset_->empty()) dset_.reset();
    }
    su.dist = su.wave = su.draws = nullptr;
    if (draws_) {  // the lanes compute it from the shared tables
      su.dist_amplitude = sc.dist_amplitude;
      su.wave = wave_->rows();
      su.draws = draws_->rows();
    }
    if (dset_) {
      dist_.reset(new double[static_cast<std::size_t>(n_) * 6]);
      su.dist = dist_.get();
    }
    if (job.sensing) {
      event_.reset(new unsigned char[static_cast<std::size_t>(n_) * 12]);
      noise_.reset(new double[static_cast<std::size_t>(n_) * 12]);
      su.event = event_.get();
      su.noise = noise_.get();
    }
    sensing_ = job.sensing;
    su.extend = [](void* self, long k) {
      Tables& t = *static_cast<Tables*>(self);
      std::lock_guard<std::mutex> hold(*t.lock_);
      return t.extend(k);
    };
    su.tables = this;
  }

  // Rows up to step k (at least), in blocks; returns the first step not drawn.
  long extend(long k) {
    const long upto = std::min(n_, std::max(k, done_ + kBlock - 1));
    ref_table_->extend(upto);
    if (draws_) {
      wave_->extend(std::min(upto, n_ - 1));
      draws_->extend(std::min(upto, n_ - 1));
    }
    if (dist_ || sensing_)
      for (long i = done_; i <= std::min(upto, n_ - 1); ++i) {
        if (dist_) disturbance_row(i);
        if (sensing_) sensor_row(i);
      }
    done_ = std::max(done_, upto + 1);
    return done_;
  }

 private:
  static constexpr long kBlock = 512;

  void disturbance_row(long k) {
    double* row = dist_.get() + k * 6;
    const DisturbanceSample d = dset_->sample(static_cast<double>(k) * dt_);
    for (int i = 0; i < 3; ++i) {
      row[i] = d.accel[i];
      row[3 + i] = d.wind[i];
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
  std::shared_ptr<RefTable> ref_table_;
  std::shared_ptr<WaveTable> wave_;    // the paper disturbance's wave
  std::shared_ptr<DrawTable> draws_;   // and its draws (null: no paper disturbance)
  std::mutex* lock_;
  std::optional<DisturbanceSet> dset_;
  Stream noise_stream_;
  bool sensing_ = false;
  long done_ = 0;
  std::unique_ptr<double[]> dist_, noise_;
  std::unique_ptr<unsigned char[]> event_;
};

}  // namespace
}  // namespace quadbench
