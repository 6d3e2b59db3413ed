// Names and bounds of a controller's parameters, and the check every gains vector passes.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace quadbench {

enum Axis : int { kX = 0, kY, kZ, kPhi, kTheta, kPsi, kAxes };

inline constexpr std::array<const char*, kAxes> kAxisNames = {"x", "y", "z", "phi", "theta", "psi"};

// One parameter symbol of an axis and its bounds.
struct SymbolBounds {
  std::string symbol;
  double lower, upper;
};

// Names and bounds of a controller's parameters in the order the gains vector uses:
// axis-major (x, y, z, phi, theta, psi), then the controller's own symbol order.
// The five laws of the paper take the same symbols on every axis; a law may take
// different ones per axis (geo: kx, kv on x, y, z and kR, kOmega, N on phi, theta, psi).
struct ParamSpec {
  std::string controller;
  // The distinct symbols in first-use order: for a uniform spec, the symbols of every
  // axis, e.g. {"a1", "a2", "N"}; geo: {"kx", "kv", "kR", "kOmega", "N"}.
  std::vector<std::string> symbols;
  // kAxes lists, the symbols each axis takes in order; empty when the names are not
  // all "axis.symbol" (a Python law may name its parameters freely).
  std::vector<std::vector<std::string>> axis_symbols;
  std::vector<std::string> names;  // "axis.symbol"
  std::vector<double> lower, upper;

  std::size_t size() const { return names.size(); }
  // Every axis takes the same symbols.
  bool uniform() const;
  // For messages: "3 per axis: a1, a2, N" or "x, y, z: kx, kv; phi, theta, psi: kR, kOmega, N".
  std::string describe() const;
};

// The same symbols and bounds on every axis (the five laws of the paper).
ParamSpec build_spec(std::string controller, std::vector<std::string> symbols,
                     std::vector<double> lower, std::vector<double> upper);

// Each axis its own symbols and bounds.
ParamSpec build_spec(std::string controller,
                     const std::array<std::vector<SymbolBounds>, kAxes>& per_axis);

// A spec from bare names and bounds (runtime-registered or Python laws): symbols and
// axis_symbols are derived from names of the form "axis.symbol". Throws
// std::invalid_argument for an empty list, mismatched lengths, duplicate or empty
// names, non-finite bounds or lower > upper.
ParamSpec spec_from_names(std::string controller, std::vector<std::string> names,
                          std::vector<double> lower, std::vector<double> upper);

// Throws std::invalid_argument naming the first bad parameter (wrong count, not
// finite, outside its bounds).
void check_gains(const ParamSpec& spec, const std::vector<double>& gains);

std::string join(const std::vector<std::string>& items, const char* sep = ", ");

}  // namespace quadbench
