#include "control/param_spec.hpp"

#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

namespace quadbench {

std::string join(const std::vector<std::string>& items, const char* sep) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : sep) + s;
  return out;
}

bool ParamSpec::uniform() const {
  if (axis_symbols.size() != kAxes) return false;
  for (const auto& a : axis_symbols)
    if (a != axis_symbols.front()) return false;
  return true;
}

std::string ParamSpec::describe() const {
  if (uniform())
    return std::to_string(symbols.size()) + " per axis: " + join(axis_symbols.front());
  if (axis_symbols.size() != kAxes) return join(names);
  // Consecutive axes with the same symbols share one group.
  std::string out;
  for (int a = 0; a < kAxes;) {
    int b = a;
    std::vector<std::string> axes;
    while (b < kAxes && axis_symbols[b] == axis_symbols[a]) axes.push_back(kAxisNames[b++]);
    out += (out.empty() ? "" : "; ") + join(axes) + ": " +
           (axis_symbols[a].empty() ? std::string("none") : join(axis_symbols[a]));
    a = b;
  }
  return out;
}

ParamSpec build_spec(std::string controller, std::vector<std::string> symbols,
                     std::vector<double> lower, std::vector<double> upper) {
  std::vector<SymbolBounds> axis;
  for (std::size_t i = 0; i < symbols.size(); ++i) axis.push_back({symbols[i], lower[i], upper[i]});
  std::array<std::vector<SymbolBounds>, kAxes> per_axis;
  per_axis.fill(axis);
  return build_spec(std::move(controller), per_axis);
}

ParamSpec build_spec(std::string controller,
                     const std::array<std::vector<SymbolBounds>, kAxes>& per_axis) {
  ParamSpec spec;
  spec.controller = std::move(controller);
  for (int a = 0; a < kAxes; ++a) {
    std::vector<std::string> syms;
    for (const SymbolBounds& sb : per_axis[a]) {
      spec.names.push_back(std::string(kAxisNames[a]) + "." + sb.symbol);
      spec.lower.push_back(sb.lower);
      spec.upper.push_back(sb.upper);
      syms.push_back(sb.symbol);
      bool seen = false;
      for (const auto& s : spec.symbols) seen = seen || s == sb.symbol;
      if (!seen) spec.symbols.push_back(sb.symbol);
    }
    spec.axis_symbols.push_back(std::move(syms));
  }
  return spec;
}

ParamSpec spec_from_names(std::string controller, std::vector<std::string> names,
                          std::vector<double> lower, std::vector<double> upper) {
  const std::string who = "controller '" + controller + "': ";
  if (names.empty()) throw std::invalid_argument(who + "it declares no parameters");
  if (lower.size() != names.size() || upper.size() != names.size())
    throw std::invalid_argument(who + "names, lower and upper must have the same length");
  std::set<std::string> seen;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) throw std::invalid_argument(who + "a parameter name is empty");
    if (!seen.insert(names[i]).second)
      throw std::invalid_argument(who + "parameter '" + names[i] + "' is declared twice");
    if (!std::isfinite(lower[i]) || !std::isfinite(upper[i]) || lower[i] > upper[i]) {
      std::ostringstream msg;
      msg << who << "parameter '" << names[i] << "' has bounds [" << lower[i] << ", " << upper[i]
          << "]; allowed: finite lower <= upper";
      throw std::invalid_argument(msg.str());
    }
  }
  ParamSpec spec;
  spec.controller = std::move(controller);
  // Derive the per-axis symbols when every name is "axis.symbol", axis-major.
  std::vector<std::vector<std::string>> per_axis(kAxes);
  int last_axis = 0;
  bool axis_major = true;
  for (const auto& n : names) {
    const auto dot = n.find('.');
    int axis = -1;
    for (int a = 0; a < kAxes && dot != std::string::npos; ++a)
      if (n.compare(0, dot, kAxisNames[a]) == 0 && dot == std::string(kAxisNames[a]).size())
        axis = a;
    if (axis < last_axis) {
      axis_major = false;
      break;
    }
    last_axis = axis;
    per_axis[axis].push_back(n.substr(dot + 1));
  }
  for (const auto& syms : (axis_major ? per_axis : std::vector<std::vector<std::string>>{}))
    for (const auto& s : syms) {
      bool have = false;
      for (const auto& t : spec.symbols) have = have || t == s;
      if (!have) spec.symbols.push_back(s);
    }
  if (axis_major)
    spec.axis_symbols = std::move(per_axis);
  else
    spec.symbols = names;
  spec.names = std::move(names);
  spec.lower = std::move(lower);
  spec.upper = std::move(upper);
  return spec;
}

void check_gains(const ParamSpec& spec, const std::vector<double>& gains) {
  if (gains.size() != spec.size()) {
    std::ostringstream msg;
    msg << "gains: " << spec.controller << " takes " << spec.size() << " parameters ("
        << spec.describe() << "), got " << gains.size();
    throw std::invalid_argument(msg.str());
  }
  for (std::size_t i = 0; i < gains.size(); ++i) {
    if (!std::isfinite(gains[i]) || gains[i] < spec.lower[i] || gains[i] > spec.upper[i]) {
      std::ostringstream msg;
      msg << "gains: " << spec.names[i] << " = " << gains[i] << " is outside its range ["
          << spec.lower[i] << ", " << spec.upper[i] << "]";
      throw std::invalid_argument(msg.str());
    }
  }
}

}  // namespace quadbench
