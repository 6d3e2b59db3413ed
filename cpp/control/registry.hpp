// The one list of controllers this build knows. Adding a law: its file in
// cpp/control/ and one line in registry.cpp (docs/extending.md).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "control/controller.hpp"

namespace quadbench {

struct ControllerEntry {
  std::string name;         // lower case, e.g. "bsc"; the gains files' "controller"
  std::string description;  // one line
  bool beyond_paper = false;  // not one of the paper's five
  ParamSpec spec;             // spec.controller is set to name on registration
  // Builds the law from gains already checked against spec.
  std::function<std::unique_ptr<Controller>(const std::vector<double>&)> make;
};

// Names of the registered controllers: the built-in ones in the registry's order
// (the paper's five, then the others), then any registered at run time.
std::vector<std::string> controller_names();

// The entry of a name; throws std::invalid_argument naming the allowed ones.
const ControllerEntry& controller_entry(std::string_view name);

// Every entry, in controller_names() order.
std::vector<ControllerEntry> controller_entries();

// Throws std::invalid_argument naming the allowed controllers for an unknown name.
const ParamSpec& param_spec(std::string_view controller);

// Checks the gains (count, finite, within bounds) and builds the controller;
// throws std::invalid_argument naming the first bad parameter.
std::unique_ptr<Controller> make_controller(std::string_view controller,
                                            const std::vector<double>& gains);

// Adds a controller at run time (tests, embedding programs). Throws
// std::invalid_argument for an empty or taken name, a missing factory or a
// malformed spec (empty, mismatched lengths, duplicate names, bad bounds).
// Safe to call concurrently with lookups.
void register_controller(ControllerEntry entry);

// For the registry's lines: a factory that constructs Law from the gains.
template <class Law>
std::unique_ptr<Controller> make_law(const std::vector<double>& gains) {
  return std::make_unique<Law>(gains);
}

}  // namespace quadbench
