#include "controller.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "controllers.hpp"

namespace quadbench {

namespace {

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

}  // namespace

const std::vector<std::string>& controller_names() {
  static const std::vector<std::string> names = {"pid", "bsc", "ibsc", "smc", "ismc"};
  return names;
}

ParamSpec build_spec(std::string controller, std::vector<std::string> symbols,
                     std::vector<double> lower, std::vector<double> upper) {
  ParamSpec spec;
  spec.controller = std::move(controller);
  for (const char* axis : kAxisNames) {
    for (std::size_t i = 0; i < symbols.size(); ++i) {
      spec.names.push_back(std::string(axis) + "." + symbols[i]);
      spec.lower.push_back(lower[i]);
      spec.upper.push_back(upper[i]);
    }
  }
  spec.symbols = std::move(symbols);
  return spec;
}

const ParamSpec& param_spec(std::string_view controller) {
  if (controller == "pid") return PidController::Spec();
  if (controller == "bsc") return BscController::Spec();
  if (controller == "ibsc") return IbscController::Spec();
  if (controller == "smc") return SmcController::Spec();
  if (controller == "ismc") return IsmcController::Spec();
  throw std::invalid_argument("controller: unknown name '" + std::string(controller) +
                              "'; allowed: " + join(controller_names()));
}

std::unique_ptr<Controller> make_controller(std::string_view controller,
                                            const std::vector<double>& gains) {
  const ParamSpec& spec = param_spec(controller);
  if (gains.size() != spec.size()) {
    std::ostringstream msg;
    msg << "gains: " << controller << " takes " << spec.size() << " parameters ("
        << spec.symbols.size() << " per axis: " << join(spec.symbols) << "), got " << gains.size();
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
  if (controller == "pid") return std::make_unique<PidController>(gains);
  if (controller == "bsc") return std::make_unique<BscController>(gains);
  if (controller == "ibsc") return std::make_unique<IbscController>(gains);
  if (controller == "smc") return std::make_unique<SmcController>(gains);
  return std::make_unique<IsmcController>(gains);
}

}  // namespace quadbench
