// The interface shared by the five controllers of Sec. 3.
//
// A controller is a set of six single-axis laws (x, y, z, phi, theta, psi), each
// fed the axis' error e, its filtered derivative de, its integral xi and the
// reference's second derivative. The simulator owns the filters and integrators,
// so a controller object holds only its gains and can be shared read-only.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace quadbench {

enum Axis : int { kX = 0, kY, kZ, kPhi, kTheta, kPsi, kAxes };

inline constexpr std::array<const char*, kAxes> kAxisNames = {"x", "y", "z", "phi", "theta", "psi"};

struct AxisSignals {
  double e = 0.0;       // reference - measured
  double de = 0.0;      // filtered derivative of e (Eq. 13)
  double xi = 0.0;      // integral of e
  double dd_ref = 0.0;  // second derivative of the reference
};

// Names and bounds of a controller's parameters in the order the gains vector uses:
// axis-major (x, y, z, phi, theta, psi), then the controller's own symbol order.
struct ParamSpec {
  std::string controller;
  std::vector<std::string> symbols;  // per axis, e.g. {"a1", "a2", "N"}
  std::vector<std::string> names;    // "axis.symbol", 6 * symbols.size() of them
  std::vector<double> lower, upper;
  std::size_t size() const { return names.size(); }
};

class Controller {
 public:
  virtual ~Controller() = default;

  // Position axes: the virtual acceleration u (m/s^2). Attitude axes: the
  // commanded angular acceleration (rad/s^2) unless torque_output() is true.
  virtual double law(int axis, const AxisSignals& sig) const = 0;

  // PID drives the attitude axes' torques directly (Eq. 15); the model-based
  // laws give an angular acceleration that the simulator turns into torque.
  virtual bool torque_output() const { return false; }

  virtual const ParamSpec& spec() const = 0;

  // The axis' filter corner N, rad/s (its last parameter).
  double corner(int axis) const { return gain(axis, per_axis_ - 1); }

 protected:
  Controller(std::vector<double> gains, std::size_t per_axis)
      : gains_(std::move(gains)), per_axis_(per_axis) {}
  double gain(int axis, std::size_t i) const { return gains_[axis * per_axis_ + i]; }

 private:
  std::vector<double> gains_;
  std::size_t per_axis_;
};

// The controllers this build knows, in the paper's order.
const std::vector<std::string>& controller_names();

// Throws std::invalid_argument naming the allowed controllers for an unknown name.
const ParamSpec& param_spec(std::string_view controller);

// Checks the gains (count, finite, within bounds) and builds the controller;
// throws std::invalid_argument naming the first bad parameter.
std::unique_ptr<Controller> make_controller(std::string_view controller,
                                            const std::vector<double>& gains);

// Helper for the controllers' own spec tables.
ParamSpec build_spec(std::string controller, std::vector<std::string> symbols,
                     std::vector<double> lower, std::vector<double> upper);

}  // namespace quadbench
