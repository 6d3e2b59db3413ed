// Control laws in C++ plugins (cpp/control/plugin.hpp): a shared object dlopened once per
// process and per file, checked (factory symbol, interface version, ABI, its laws'
// tables), and kept loaded for the process's life. Each law of it is bound as
// pyquad._core.PluginController; its runs are flown on the scalar engine like a
// built-in law, with no GIL.
#pragma once

#include <pybind11/pybind11.h>

#include <memory>
#include <string>
#include <vector>

#include "control/controller.hpp"

struct quadbench_plugin;

namespace quadbench::plugin_law {

namespace py = pybind11;

// A loaded plugin file (never unloaded once a law of it is known).
struct PluginLibrary {
  std::string path;
  void* handle = nullptr;
  const quadbench_plugin* plugin = nullptr;
};

// One law of a plugin: what PluginController holds.
struct PluginLawSpec {
  std::shared_ptr<const PluginLibrary> library;
  std::size_t index = 0;  // into the plugin's laws
  std::string label;      // the law's name
  std::string description;
  ParamSpec spec;
  std::vector<double> defaults;  // empty: none given
};

// Checks the gains against the law's spec and creates it; invalid_argument for bad gains,
// ControllerError when the plugin's create() fails.
std::unique_ptr<Controller> make_plugin_law(const std::shared_ptr<const PluginLawSpec>& def,
                                            const std::vector<double>& gains);

// Registers pyquad._core.PluginController and load_plugin.
void bind(py::module_& m);

}  // namespace quadbench::plugin_law
