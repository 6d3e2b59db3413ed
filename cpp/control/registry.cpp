#include "control/registry.hpp"

#include <deque>
#include <mutex>
#include <shared_mutex>
#include <stdexcept>

#include "control/bsc.hpp"
#include "control/cascade.hpp"
#include "control/geo.hpp"
#include "control/ibsc.hpp"
#include "control/indi.hpp"
#include "control/ismc.hpp"
#include "control/lqr.hpp"
#include "control/mpc.hpp"
#include "control/pid.hpp"
#include "control/smc.hpp"

namespace quadbench {

namespace {

// The built-in controllers, one line each: name, description, beyond the paper, spec, factory.
std::deque<ControllerEntry> builtin() {
  return {
      {"pid", "classical PID, attitude torques direct (Eq. 14/15)", false, PidController::Spec(),
       make_law<PidController>},
      {"bsc", "backstepping (Eq. 31/33)", false, BscController::Spec(), make_law<BscController>},
      {"ibsc", "integral backstepping (Eq. 48/50)", false, IbscController::Spec(),
       make_law<IbscController>},
      {"smc", "sliding mode with tanh boundary layer (Eq. 56/57, 66)", false,
       SmcController::Spec(), make_law<SmcController>},
      {"ismc", "integral sliding mode (Eq. 64/65, 66)", false, IsmcController::Spec(),
       make_law<IsmcController>},
      {"geo", "geometric tracking on SE(3), Lee, Leok and McClamroch (2010)", true,
       GeoController::Spec(), make_law<GeoController>},
      {"cascade", "PX4's cascaded P/PID (position, velocity, attitude, rate)", true,
       CascadeController::Spec(), make_law<CascadeController>},
      {"indi", "INDI on angular acceleration (Smeur, de Croon, Chu 2016), flatness outer loop",
       true, IndiController::Spec(), make_law<IndiController>},
      {"lqr", "LQR about the reference (hover linearisation, discrete DARE)", true,
       LqrController::Spec(), make_law<LqrController>},
      {"mpc", "linear MPC on the hover error model, 100 Hz, own ADMM QP", true,
       MpcController::Spec(), make_law<MpcController>},
  };
}

// A deque: registering appends without moving the entries that param_spec()
// references point into.
struct Registry {
  std::shared_mutex mutex;
  std::deque<ControllerEntry> entries = builtin();
};

Registry& registry() {
  static Registry r;
  return r;
}

const ControllerEntry* find(const Registry& r, std::string_view name) {
  for (const auto& e : r.entries)
    if (e.name == name) return &e;
  return nullptr;
}

}  // namespace

std::vector<std::string> controller_names() {
  Registry& r = registry();
  std::shared_lock lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& e : r.entries) names.push_back(e.name);
  return names;
}

std::vector<ControllerEntry> controller_entries() {
  Registry& r = registry();
  std::shared_lock lock(r.mutex);
  return {r.entries.begin(), r.entries.end()};
}

const ControllerEntry& controller_entry(std::string_view name) {
  Registry& r = registry();
  {
    std::shared_lock lock(r.mutex);
    if (const ControllerEntry* e = find(r, name)) return *e;
  }
  throw std::invalid_argument("controller: unknown name '" + std::string(name) +
                              "'; allowed: " + join(controller_names()));
}

const ParamSpec& param_spec(std::string_view controller) {
  return controller_entry(controller).spec;
}

std::unique_ptr<Controller> make_controller(std::string_view controller,
                                            const std::vector<double>& gains) {
  const ControllerEntry& entry = controller_entry(controller);
  check_gains(entry.spec, gains);
  return entry.make(gains);
}

void register_controller(ControllerEntry entry) {
  if (entry.name.empty()) throw std::invalid_argument("register_controller: the name is empty");
  if (!entry.make)
    throw std::invalid_argument("register_controller: '" + entry.name + "' has no factory");
  // Re-derive the spec from its names and bounds: that checks them all.
  ParamSpec checked = spec_from_names(entry.name, entry.spec.names, entry.spec.lower,
                                      entry.spec.upper);
  if (entry.spec.symbols.empty()) entry.spec.symbols = checked.symbols;
  if (entry.spec.axis_symbols.empty()) entry.spec.axis_symbols = checked.axis_symbols;
  entry.spec.controller = entry.name;
  Registry& r = registry();
  std::unique_lock lock(r.mutex);
  if (find(r, entry.name))
    throw std::invalid_argument("register_controller: a controller named '" + entry.name +
                                "' is already registered");
  r.entries.push_back(std::move(entry));
}

}  // namespace quadbench
