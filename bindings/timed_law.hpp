// A law wrapped so that its control steps are timed: the league's compute time per step
// (docs/league.md, "Metrics"). The clock is read around every step of the wrapped law's
// run; the clock's own cost (two reads, measured at construction) is subtracted.
#pragma once

#include <algorithm>
#include <chrono>
#include <memory>

#include "control/controller.hpp"

namespace quadbench {

class TimedLaw final : public Controller {
 public:
  explicit TimedLaw(std::unique_ptr<Controller> inner) : inner_(std::move(inner)) {
    using clock = std::chrono::steady_clock;
    // The cost of one empty timed region: its minimum over many tries.
    double best = 1e9;
    for (int i = 0; i < 2000; ++i) {
      const auto a = clock::now();
      const auto b = clock::now();
      best = std::min(best, std::chrono::duration<double>(b - a).count());
    }
    overhead_ = best;
  }
  const ParamSpec& spec() const override { return inner_->spec(); }
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override {
    return std::make_unique<Run>(inner_->start(ctx), const_cast<TimedLaw*>(this));
  }
  // Seconds inside the law's steps, and steps timed, over every run since construction.
  double seconds() const { return seconds_; }
  long steps() const { return steps_; }

 private:
  class Run final : public ControlRun {
   public:
    Run(std::unique_ptr<ControlRun> inner, TimedLaw* owner)
        : inner_(std::move(inner)), owner_(owner) {}
    ControlOutput step(const ControlInput& in) override {
      const auto a = std::chrono::steady_clock::now();
      ControlOutput out = inner_->step(in);
      const auto b = std::chrono::steady_clock::now();
      owner_->seconds_ += std::chrono::duration<double>(b - a).count() - owner_->overhead_;
      ++owner_->steps_;
      return out;
    }

   private:
    std::unique_ptr<ControlRun> inner_;
    TimedLaw* owner_;
  };

  std::unique_ptr<Controller> inner_;
  double overhead_ = 0.0;
  double seconds_ = 0.0;
  long steps_ = 0;
};

}  // namespace quadbench
