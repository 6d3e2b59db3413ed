// A closed-loop run: reference, controller, outer loop, plant and RK4 at a fixed
// step, with the ITSE, divergence detection and early abandon.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "control/outer_loop.hpp"
#include "model/params.hpp"
#include "model/plant.hpp"
#include "sim/scenario.hpp"
#include "sim/trajectory.hpp"

namespace quadbench {

struct SimConfig {
  double duration = 20.0;  // s
  double dt = 0.001;       // s, control and integration step
  // Stop as soon as the running ITSE exceeds this ("abandoned"); inf = never.
  double itse_threshold = std::numeric_limits<double>::infinity();
  double position_error_bound = 100.0;         // m, Euclidean
  double yaw_error_bound = 3.141592653589793;  // rad
  OuterLoopConfig outer;
  QuadParams params;  // the model the controllers assume (params.m: the nominal mass)
  double corner_scale = 1.0;          // readings: N in rad/s (1) or Hz (2 pi)
  bool exact_position_rates = false;  // readings: position de exact instead of filtered
  State initial_state = (State() << 5.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0).finished();
};

enum class Status { kOk = 0, kDiverged = 1, kAbandoned = 2 };

// Actuator effort over a run's control steps, from the inputs applied and the rotor
// speeds (the recording's U and rotor columns), so that a tuner can weigh tracking
// against effort without recording a trajectory.
struct Effort {
  double peak_thrust = 0.0;       // max U1, N
  double peak_rotor_speed = 0.0;  // max w_i, rad/s
  double thrust_dev_sq = 0.0;     // sum of (U1 - plant mass g)^2 over the steps, N^2
  double rotor_energy = 0.0;      // sum of km sum(w_i^3) dt: the rotors' aerodynamic work, J

  void add(double u1, const double* w, double hover_thrust, double km, double dt) {
    peak_thrust = u1 > peak_thrust ? u1 : peak_thrust;
    double cubes = 0.0;
    for (int i = 0; i < 4; ++i) {
      peak_rotor_speed = w[i] > peak_rotor_speed ? w[i] : peak_rotor_speed;
      cubes += w[i] * w[i] * w[i];
    }
    const double dev = u1 - hover_thrust;
    thrust_dev_sq += dev * dev;
    rotor_energy += km * cubes * dt;
  }
};
const char* status_name(Status s);

// Why a run stopped early, as SimSummary::reason says it (both engines say the same).
namespace stop_reason {
inline constexpr const char kNotFinite[] = "state is not finite";
inline constexpr const char kPhi[] = "|phi| reached pi/2";
inline constexpr const char kTheta[] = "|theta| reached pi/2";
inline constexpr const char kPosition[] = "position error exceeded its bound";
inline constexpr const char kYaw[] = "yaw error exceeded its bound";
inline constexpr const char kThreshold[] = "ITSE exceeded the threshold";
}  // namespace stop_reason

struct SimSummary {
  double itse = 0.0;  // full ITSE if ok; partial (a lower bound) otherwise
  Status status = Status::kOk;
  std::string reason;  // why a run stopped early; empty if ok
  double t_end = 0.0;  // s: duration if ok, else the time the run stopped
  long steps = 0;      // control steps taken (RK4 steps = steps, or steps - 1 if stopped)
  // Tuner's cost: itse if ok or abandoned, divergence_penalty() if diverged.
  double cost = 0.0;
  // What the tracking cost in actuator effort, over the steps taken (as recorded):
  Effort effort;
};

// Per control step k (t_k = k dt), row-major, n = steps rows.
struct Recording {
  std::vector<double> t;          // n
  std::vector<double> state;      // n x 12, at t_k
  std::vector<double> reference;  // n x 4: xd, yd, zd, psi_d
  std::vector<double> command;    // n x 2: phi_d, theta_d (saturated)
  std::vector<double> inputs;     // n x 4: U1..U4 as applied to the plant
  std::vector<double> errors;     // n x 6: e_x, e_y, e_z, e_phi, e_theta, e_psi
  std::vector<double> rotor;      // n x 4: rotor speeds w1..w4, rad/s
  void reserve(long n);
};

// Throws std::invalid_argument naming the bad setting and what is allowed.
void validate(const SimConfig& cfg);
void validate(const Scenario& sc);
long step_count(const SimConfig& cfg);

// One closed-loop run of ctrl (either kind: an AxisController or a full-state law).
// An exception thrown by the law's step (ControllerError) propagates.
// What a law is told of the run it flies (both engines build it so).
ControlContext control_context(const Scenario& sc, const SimConfig& cfg);

SimSummary simulate(const Controller& ctrl, const Scenario& sc, const SimConfig& cfg,
                    const Reference& ref, Recording* rec = nullptr);

// The plant and RK4 alone, for independent checks: inputs (n x 4, row-major)
// held over each step, Wr from their mixing, optional disturbance (n x 3 or empty).
// Returns (n + 1) x 12 states, row-major.
std::vector<double> integrate_plant(const State& s0, const std::vector<double>& inputs, double dt,
                                    double mass, const std::vector<double>& disturbance,
                                    const QuadParams& p = QuadParams());

}  // namespace quadbench
