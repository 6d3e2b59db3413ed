// The interface every controller implements.
//
// A Controller is immutable: it holds its gains and can be shared read-only across
// threads. For each run the simulator asks it for a ControlRun, a fresh object that
// keeps whatever the law needs between control steps (filters, integrators) and is
// stepped once per control step. Two kinds implement it:
//   - the five laws of the paper are AxisControllers (axis_controller.hpp): six
//     single-axis laws inside the shared loop of Sec. 3 (outer loop, Eq. 12);
//   - a full-state law (e.g. geo) implements start() itself and maps the whole
//     measured state and reference sample to U1..U4 and a commanded attitude.
#pragma once

#include <array>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "control/outer_loop.hpp"
#include "control/param_spec.hpp"
#include "control/reference_sample.hpp"
#include "model/params.hpp"
#include "model/plant.hpp"

namespace quadbench {

// Fixed for one run.
struct ControlContext {
  QuadParams params;      // the model the law assumes (nominal mass 5.2 kg)
  OuterLoopConfig outer;  // tilt limit and thrust floor
  double dt = 0.001;      // s, the control step
  // Readings of what the paper leaves open (docs/scenarios.md, [readings]):
  double corner_scale = 1.0;          // a gain N means N * corner_scale rad/s (2 pi: Hz)
  bool exact_position_rates = false;  // position-axis de from measured velocity, not filtered
  // The plant is the rigid body (docs/model.md): the state's angle rates are Euler rates,
  // not body rates, and the rotors' gyroscopic moment has the rigid body's sign. Laws that
  // need body rates (geo) convert; the paper's five fly as written.
  bool rigid_body = false;
  // The vehicle's rotor-speed limit (rad/s; inf: none), the scenario's max_rotor_speed: a law
  // that plans within its actuators' range (mpc) reads it.
  double max_rotor_speed = std::numeric_limits<double>::infinity();
};

// What a law sees at one control step t_k.
struct ControlInput {
  double t;                    // s
  const State& state;          // measured state (exact)
  const AngleTrig& trig;       // sines and cosines of state's phi, theta, psi
  const ReferenceSample& ref;  // reference at t
  double wr_prev;              // rotor relative speed of the previous step, rad/s (0 at t = 0)
  // The four rotor speeds (rad/s) as an ESC reports them: the plant's rotor states where
  // rotor lag is modelled, else the previous step's commanded (allocated) speeds; at t = 0
  // the plant's hover speed. For laws that work in increments of the actuators (indi).
  std::array<double, 4> w_prev{};
};

struct ControlOutput {
  Inputs U = Inputs::Zero();  // U1 (N), U2..U4 (N m), before mixing and any rotor limit
  double phi_d = 0.0;         // commanded attitude (rad), recorded and used by the ITSE
  double theta_d = 0.0;
};

// One run's controller state; stepped once per control step, in time order.
class ControlRun {
 public:
  virtual ~ControlRun() = default;
  virtual ControlOutput step(const ControlInput& in) = 0;
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual const ParamSpec& spec() const = 0;
  // A fresh per-run state, at rest. Must be safe to call concurrently.
  virtual std::unique_ptr<ControlRun> start(const ControlContext& ctx) const = 0;
};

// A law that cannot go on (e.g. a Python law that raised or returned a bad value)
// throws this from ControlRun::step; simulate() lets it propagate.
class ControllerError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace quadbench
