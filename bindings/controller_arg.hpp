// A controller argument of the bindings: a registered law's name, a PythonController or a
// PluginController (a C++ law loaded from a shared object).
#pragma once

#include <pybind11/pybind11.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "batch/batch.hpp"
#include "control/registry.hpp"
#include "plugin_law.hpp"
#include "python_law.hpp"

namespace quadbench::bindings {

struct ControllerArg {
  std::string name;
  const ParamSpec* spec = nullptr;
  std::shared_ptr<const py_law::PythonLawSpec> python;
  std::shared_ptr<const plugin_law::PluginLawSpec> plugin;

  explicit ControllerArg(const pybind11::object& c) {
    namespace py = pybind11;
    if (py::isinstance<py::str>(c)) {
      name = c.cast<std::string>();
      spec = &param_spec(name);
    } else if (py::isinstance<py_law::PythonLawSpec>(c)) {
      python = c.cast<std::shared_ptr<py_law::PythonLawSpec>>();
      name = python->label;
      spec = &python->spec;
    } else if (py::isinstance<plugin_law::PluginLawSpec>(c)) {
      plugin = c.cast<std::shared_ptr<plugin_law::PluginLawSpec>>();
      name = plugin->label;
      spec = &plugin->spec;
    } else {
      throw std::invalid_argument(
          "controller: expected a controller name, a PythonController or a PluginController, "
          "got " + py::repr(c).cast<std::string>());
    }
  }

  // How `engine` ("auto", "scalar" or "batched", checked by the caller) flies this law: the
  // batched engine's lane code (a law of batch/lanes/list.hpp); the batched engine stepping
  // each row's scalar law lane by lane (simulate_rows_by_lane: mpc, compiled Python laws,
  // plugins); or the scalar engine (an interpreted Python law, "scalar", or no SIMD target).
  // "batched" with neither batched path is an error naming the law.
  enum class Path { kScalar, kBatched, kByLane };
  Path path(const std::string& engine) const {
    Path p = Path::kScalar;
    if (engine != "scalar" && simd_target() != "scalar") {
      if (!python && !plugin && batch_supported(name))
        p = Path::kBatched;
      else if (!python || python->step)
        p = Path::kByLane;
    }
    if (engine == "batched" && p == Path::kScalar)
      throw std::invalid_argument(
          "engine: 'batched' is not available for " + name + " (target " + simd_target() +
          (python ? "; an interpreted Python law flies on the scalar engine" : "") +
          "); allowed: auto, scalar");
    return p;
  }

  std::unique_ptr<Controller> make(const std::vector<double>& gains) const {
    if (python) return std::make_unique<py_law::PythonLaw>(python, gains);
    if (plugin) return plugin_law::make_plugin_law(plugin, gains);
    return make_controller(name, gains);
  }
};

}  // namespace quadbench::bindings
