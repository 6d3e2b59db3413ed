#include "plugin_law.hpp"

#include <dlfcn.h>
#include <pybind11/stl.h>

#include <cctype>
#include <map>
#include <mutex>
#include <stdexcept>

#include "control/plugin.hpp"
#include "control/registry.hpp"

namespace quadbench::plugin_law {

namespace {

[[noreturn]] void refuse(const std::string& path, const std::string& why) {
  throw ControllerError("controller: plugin '" + path + "': " + why);
}

std::string dl_error() {
  const char* e = dlerror();
  return e ? e : "no reason given";
}

bool good_name(const char* s) {
  if (!s || !*s || !std::isalnum(static_cast<unsigned char>(*s))) return false;
  for (; *s; ++s) {
    const unsigned char c = static_cast<unsigned char>(*s);
    if (!std::isalnum(c) && c != '_' && c != '.' && c != '-') return false;
  }
  return true;
}

// The plugin's ABI record against this module's: empty if they agree, else what differs.
std::string abi_mismatch(const quadbench_abi& theirs) {
  static const quadbench_abi ours = QUADBENCH_PLUGIN_ABI;
  static const char* kSizeNames[] = {"ControlContext", "ControlInput", "ControlOutput",
                                     "ReferenceSample", "State", "ParamSpec",
                                     "std::vector<double>", "std::unique_ptr<ControlRun>"};
  const std::string built = std::string(" (the plugin was built by '") +
                            (theirs.compiler ? theirs.compiler : "?") + "', quadbench by '" +
                            ours.compiler + "')";
  if (theirs.gxx_abi != ours.gxx_abi)
    return "its C++ ABI version is " + std::to_string(theirs.gxx_abi) + ", quadbench's " +
           std::to_string(ours.gxx_abi) + built;
  if (theirs.cxx11_abi != ours.cxx11_abi)
    return "it was built with _GLIBCXX_USE_CXX11_ABI=" + std::to_string(theirs.cxx11_abi) +
           ", quadbench with " + std::to_string(ours.cxx11_abi) + built;
  if (theirs.stdlib_release != ours.stdlib_release)
    return "it was built against libstdc++ " + std::to_string(theirs.stdlib_release) +
           ", quadbench against " + std::to_string(ours.stdlib_release) + built;
  if (theirs.cplusplus < 201703L)
    return "it was built for C++ " + std::to_string(theirs.cplusplus) +
           "; expected -std=c++17 (201703) or later" + built;
  for (std::size_t i = 0; i < 8; ++i)
    if (theirs.sizes[i] != ours.sizes[i])
      return std::string("sizeof(") + kSizeNames[i] + ") is " + std::to_string(theirs.sizes[i]) +
             " there, " + std::to_string(ours.sizes[i]) +
             " in quadbench: it was built against other headers" + built;
  return "";
}

const quadbench_plugin* checked_plugin(const std::string& path, void* handle) {
  dlerror();
  void* sym = dlsym(handle, QUADBENCH_PLUGIN_SYMBOL);
  if (!sym)
    refuse(path, "no function " QUADBENCH_PLUGIN_SYMBOL "() (" + dl_error() +
                     "); expected a quadbench plugin, whose .cpp ends with QUADBENCH_PLUGIN(...) "
                     "(cpp/control/plugin.hpp)");
  using Factory = const quadbench_plugin* (*)();
  const quadbench_plugin* p = reinterpret_cast<Factory>(sym)();
  if (!p) refuse(path, QUADBENCH_PLUGIN_SYMBOL "() returned nothing");
  if (p->api_version != QUADBENCH_PLUGIN_API_VERSION)
    refuse(path, "plugin interface version " + std::to_string(p->api_version) +
                     "; this quadbench loads version " +
                     std::to_string(QUADBENCH_PLUGIN_API_VERSION) +
                     ": rebuild it with python -m pyquad.build_law");
  const std::string abi = abi_mismatch(p->abi);
  if (!abi.empty()) refuse(path, abi + "; rebuild it with python -m pyquad.build_law");
  if (!p->create) refuse(path, "its create function is missing");
  if (!p->laws || p->n_laws < 1 || p->n_laws > 1000)
    refuse(path, "it declares " + std::to_string(p->n_laws) + " laws; expected 1 to 1000");
  return p;
}

std::shared_ptr<PluginLawSpec> law_spec(const std::shared_ptr<const PluginLibrary>& lib,
                                        std::size_t i, const std::vector<std::string>& builtin) {
  const quadbench_law_info& info = lib->plugin->laws[i];
  const std::string where = "law " + std::to_string(i);
  if (!good_name(info.name))
    refuse(lib->path, where + ": its name is not allowed; allowed: letters, digits, '_', '.', "
                              "'-', starting with a letter or digit");
  const std::string name = info.name;
  for (const auto& b : builtin)
    if (b == name) refuse(lib->path, "law '" + name + "' has a built-in controller's name");
  if (!info.params || info.n_params < 1 || info.n_params > 100000)
    refuse(lib->path, "law '" + name + "' declares " + std::to_string(info.n_params) +
                          " parameters; expected at least one");
  std::vector<std::string> names;
  std::vector<double> lower, upper;
  for (std::size_t k = 0; k < info.n_params; ++k) {
    const quadbench_param& q = info.params[k];
    if (!q.name) refuse(lib->path, "law '" + name + "': parameter " + std::to_string(k) +
                                       " has no name");
    names.emplace_back(q.name);
    lower.push_back(q.lower);
    upper.push_back(q.upper);
  }
  auto def = std::make_shared<PluginLawSpec>();
  try {
    def->spec = spec_from_names(name, std::move(names), std::move(lower), std::move(upper));
  } catch (const std::invalid_argument& e) {
    refuse(lib->path, "law '" + name + "': " + e.what());
  }
  def->library = lib;
  def->index = i;
  def->label = name;
  def->description = info.description ? info.description : "";
  if (info.defaults) def->defaults.assign(info.defaults, info.defaults + info.n_params);
  return def;
}

// The laws of the plugin at path (as given: pyquad resolves it), loaded once per process.
std::vector<std::shared_ptr<PluginLawSpec>> load_plugin(const std::string& path) {
  static std::mutex mutex;
  static std::map<std::string, std::vector<std::shared_ptr<PluginLawSpec>>> loaded;
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = loaded.find(path); it != loaded.end()) return it->second;
  dlerror();
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle)
    refuse(path, "cannot load it (" + dl_error() +
                     "); expected a shared object built with python -m pyquad.build_law");
  auto lib = std::make_shared<PluginLibrary>();
  lib->path = path;
  lib->handle = handle;
  std::vector<std::shared_ptr<PluginLawSpec>> laws;
  try {
    lib->plugin = checked_plugin(path, handle);
    const std::vector<std::string> builtin = controller_names();
    for (std::size_t i = 0; i < lib->plugin->n_laws; ++i) {
      laws.push_back(law_spec(lib, i, builtin));
      for (std::size_t j = 0; j + 1 < laws.size(); ++j)
        if (laws[j]->label == laws.back()->label)
          refuse(path, "law '" + laws.back()->label + "' is declared twice");
    }
  } catch (...) {
    laws.clear();
    dlclose(handle);  // nothing of it was created
    throw;
  }
  loaded[path] = laws;  // the library stays loaded for the process's life
  return laws;
}

std::string who(const PluginLawSpec& d) {
  return "plugin law '" + d.label + "' (" + d.library->path + ")";
}

// Exceptions from the plugin's code become ControllerError naming the law.
class PluginRun final : public ControlRun {
 public:
  PluginRun(std::unique_ptr<ControlRun> inner, const PluginLawSpec* def)
      : inner_(std::move(inner)), def_(def) {}
  ControlOutput step(const ControlInput& in) override {
    try {
      return inner_->step(in);
    } catch (const std::exception& e) {
      throw ControllerError(who(*def_) + ": step at t = " + std::to_string(in.t) +
                            " s raised: " + e.what());
    } catch (...) {
      throw ControllerError(who(*def_) + ": step at t = " + std::to_string(in.t) +
                            " s threw a non-standard exception");
    }
  }

 private:
  std::unique_ptr<ControlRun> inner_;
  const PluginLawSpec* def_;
};

class PluginLaw final : public Controller {
 public:
  PluginLaw(std::shared_ptr<const PluginLawSpec> def, std::unique_ptr<Controller> inner)
      : def_(std::move(def)), inner_(std::move(inner)) {}
  const ParamSpec& spec() const override { return def_->spec; }
  std::unique_ptr<ControlRun> start(const ControlContext& ctx) const override {
    std::unique_ptr<ControlRun> run;
    try {
      run = inner_->start(ctx);
    } catch (const std::exception& e) {
      throw ControllerError(who(*def_) + ": start raised: " + e.what());
    } catch (...) {
      throw ControllerError(who(*def_) + ": start threw a non-standard exception");
    }
    if (!run) throw ControllerError(who(*def_) + ": start returned no run");
    return std::make_unique<PluginRun>(std::move(run), def_.get());
  }

 private:
  std::shared_ptr<const PluginLawSpec> def_;
  std::unique_ptr<Controller> inner_;
};

}  // namespace

std::unique_ptr<Controller> make_plugin_law(const std::shared_ptr<const PluginLawSpec>& def,
                                            const std::vector<double>& gains) {
  check_gains(def->spec, gains);
  char error[512] = "";
  Controller* raw = nullptr;
  try {  // QUADBENCH_PLUGIN's create() catches; a hand-written one may not
    raw = def->library->plugin->create(def->index, gains.data(), gains.size(), error,
                                       sizeof error);
  } catch (const std::exception& e) {
    throw ControllerError(who(*def) + ": creating it failed: " + e.what());
  } catch (...) {
    throw ControllerError(who(*def) + ": creating it threw a non-standard exception");
  }
  if (!raw) throw ControllerError(who(*def) + ": creating it failed: " + error);
  return std::make_unique<PluginLaw>(def, std::unique_ptr<Controller>(raw));
}

void bind(py::module_& m) {
  py::class_<PluginLawSpec, std::shared_ptr<PluginLawSpec>>(
      m, "PluginController",
      "A control law in a C++ plugin (cpp/control/plugin.hpp), flown on the scalar engine. "
      "Made by load_plugin.")
      .def_property_readonly("label", [](const PluginLawSpec& d) { return d.label; })
      .def_property_readonly("description", [](const PluginLawSpec& d) { return d.description; })
      .def_property_readonly("path", [](const PluginLawSpec& d) { return d.library->path; })
      .def_property_readonly("params",
                             [](const PluginLawSpec& d) {
                               py::list out;
                               for (std::size_t i = 0; i < d.spec.size(); ++i)
                                 out.append(py::make_tuple(d.spec.names[i], d.spec.lower[i],
                                                           d.spec.upper[i]));
                               return out;
                             })
      .def_property_readonly("defaults",
                             [](const PluginLawSpec& d) -> py::object {
                               if (d.defaults.empty()) return py::none();
                               return py::cast(d.defaults);
                             })
      .def("__repr__", [](const PluginLawSpec& d) {
        return "PluginController('" + d.label + "', '" + d.library->path + "', " +
               std::to_string(d.spec.size()) + " parameters)";
      });
  m.def("load_plugin", &load_plugin, py::arg("path"),
        "The laws of a C++ plugin file (one PluginController each), loaded once per process "
        "(dlopen RTLD_NOW | RTLD_LOCAL) and checked: the factory " QUADBENCH_PLUGIN_SYMBOL
        "(), the interface version, the C++ ABI and the laws' tables. Raises ControllerError "
        "naming the file and what was expected.");
  m.attr("PLUGIN_API_VERSION") = QUADBENCH_PLUGIN_API_VERSION;
}

}  // namespace quadbench::plugin_law
