// A control law in its own shared object, flown by quadbench without rebuilding it.
//
// A plugin is one .cpp: a Controller subclass with its ControlRun (as the built-in laws
// are written, controller.hpp), a table of its parameters and one line that exports the
// factory quadbench looks up:
//
//   #include "control/plugin.hpp"
//   class MyLaw final : public quadbench::PluginController { ... start(ctx) ... };
//   const quadbench_param kParams[] = {{"x.kp", 0.0, 100.0}, ...};
//   const double kDefaults[] = {16.0, ...};  // optional example gains
//   QUADBENCH_PLUGIN(QUADBENCH_LAW(MyLaw, "mylaw", "one line", kParams, kDefaults));
//
// Build it with `python -m pyquad.build_law mylaw.cpp` and fly it as
// `--ctrl path/to/mylaw.so:mylaw` (docs/extending.md, "A law in C++").
//
// The boundary. quadbench dlopens the file (RTLD_NOW | RTLD_LOCAL), calls the C function
// quadbench_plugin_v1() once and checks what it returns: the interface version, the C++
// ABI and the size of every type the two sides share (QuadbenchAbi). Gains are checked by
// quadbench against the parameter table before create() is called. Controller and
// ControlRun objects cross the boundary as C++ objects (virtual calls, unique_ptr), so the
// plugin must be built by a compiler of the same C++ ABI and standard library as
// quadbench (on Linux: g++ of the same major version, or clang on the same libstdc++,
// with -std=c++17). A plugin may use the headers' inline code only: the engine's compiled
// functions (attitude_command, build_spec, kmath::...) are not linked into it.
#pragma once

#include <cstddef>
#include <cstdio>
#include <exception>
#include <memory>
#include <vector>

#include "control/controller.hpp"

// Bumped whenever the structs below or the C++ types they carry change.
#define QUADBENCH_PLUGIN_API_VERSION 1
#define QUADBENCH_PLUGIN_SYMBOL "quadbench_plugin_v1"

extern "C" {

// One gain: its name ("axis.symbol" by convention, e.g. "x.kp") and bounds.
struct quadbench_param {
  const char* name;
  double lower, upper;
};

// One law of the plugin.
struct quadbench_law_info {
  const char* name;         // what follows ':' in "file.so:NAME"; letters, digits, _ . -
  const char* description;  // one line
  const quadbench_param* params;
  std::size_t n_params;
  const double* defaults;  // n_params example gains (pyquad.example_gains), or nullptr
};

// What both sides were compiled with; quadbench refuses a plugin whose values differ.
struct quadbench_abi {
  long cplusplus;         // __cplusplus
  int gxx_abi;            // __GXX_ABI_VERSION (0 if not defined)
  int cxx11_abi;          // _GLIBCXX_USE_CXX11_ABI (-1 if not defined)
  int stdlib_release;     // _GLIBCXX_RELEASE, the libstdc++ major version (0 if not defined)
  std::size_t sizes[8];   // sizeof of the shared types, QUADBENCH_PLUGIN_SIZES order
  const char* compiler;   // __VERSION__, for messages
};

// Creates law `law` (an index into laws) from n gains, already checked against its
// params. Returns a new Controller owned by the caller, or nullptr after writing why into
// error (error_size bytes, NUL-terminated).
typedef quadbench::Controller* (*quadbench_create_fn)(std::size_t law, const double* gains,
                                                      std::size_t n, char* error,
                                                      std::size_t error_size);

struct quadbench_plugin {
  int api_version;  // QUADBENCH_PLUGIN_API_VERSION
  quadbench_abi abi;
  const quadbench_law_info* laws;
  std::size_t n_laws;
  quadbench_create_fn create;
};

}  // extern "C"

#define QUADBENCH_PLUGIN_SIZES                                                         \
  {sizeof(quadbench::ControlContext), sizeof(quadbench::ControlInput),                 \
   sizeof(quadbench::ControlOutput), sizeof(quadbench::ReferenceSample),               \
   sizeof(quadbench::State), sizeof(quadbench::ParamSpec), sizeof(std::vector<double>), \
   sizeof(std::unique_ptr<quadbench::ControlRun>)}

#ifdef __GXX_ABI_VERSION
#define QUADBENCH_GXX_ABI __GXX_ABI_VERSION
#else
#define QUADBENCH_GXX_ABI 0
#endif
#ifdef _GLIBCXX_USE_CXX11_ABI
#define QUADBENCH_CXX11_ABI _GLIBCXX_USE_CXX11_ABI
#else
#define QUADBENCH_CXX11_ABI -1
#endif
#ifdef _GLIBCXX_RELEASE
#define QUADBENCH_STDLIB_RELEASE _GLIBCXX_RELEASE
#else
#define QUADBENCH_STDLIB_RELEASE 0
#endif
#ifdef __VERSION__
#define QUADBENCH_COMPILER __VERSION__
#else
#define QUADBENCH_COMPILER "unknown"
#endif

// This translation unit's ABI record (the plugin's, or quadbench's own when it loads one).
#define QUADBENCH_PLUGIN_ABI                                                        \
  {__cplusplus, QUADBENCH_GXX_ABI, QUADBENCH_CXX11_ABI, QUADBENCH_STDLIB_RELEASE, \
   QUADBENCH_PLUGIN_SIZES, QUADBENCH_COMPILER}

namespace quadbench {

// A convenient base of a plugin's law: quadbench keeps the law's ParamSpec (built from
// the parameter table), so the law need not build one; spec() here is never asked for.
class PluginController : public Controller {
 public:
  const ParamSpec& spec() const override {
    static const ParamSpec none;
    return none;
  }
};

namespace plugin_detail {

// One law of QUADBENCH_PLUGIN: its table entry and how to construct it.
struct Law {
  quadbench_law_info info;
  Controller* (*make)(const std::vector<double>& gains);
};

template <class T>
Controller* make(const std::vector<double>& gains) {
  return new T(gains);
}

template <std::size_t N>
constexpr std::size_t count(const quadbench_param (&)[N]) {
  return N;
}

inline void write_error(char* error, std::size_t size, const char* what) {
  if (error && size) std::snprintf(error, size, "%s", what);
}

// The create() of a plugin whose laws are `laws`: never lets an exception out.
inline Controller* create(const std::vector<Law>& laws, std::size_t law, const double* gains,
                          std::size_t n, char* error, std::size_t error_size) {
  try {
    if (law >= laws.size()) {
      write_error(error, error_size, "no such law index");
      return nullptr;
    }
    Controller* c = laws[law].make(std::vector<double>(gains, gains + n));
    if (!c) write_error(error, error_size, "the law's constructor returned nothing");
    return c;
  } catch (const std::exception& e) {
    write_error(error, error_size, e.what());
  } catch (...) {
    write_error(error, error_size, "the law's constructor threw a non-standard exception");
  }
  return nullptr;
}

}  // namespace plugin_detail
}  // namespace quadbench

// One law for QUADBENCH_PLUGIN: the Controller class (constructed as Class(gains), gains
// a const std::vector<double>& in params order), its name, a one-line description, its
// quadbench_param array and its defaults (an array of as many doubles, or nullptr).
#define QUADBENCH_LAW(Class, name, description, params, defaults)                   \
  quadbench::plugin_detail::Law {                                                   \
    quadbench_law_info{name, description, params,                                   \
                       quadbench::plugin_detail::count(params), defaults},          \
        &quadbench::plugin_detail::make<Class>                                      \
  }

// Exports quadbench_plugin_v1() for the laws given (one or more QUADBENCH_LAW(...)).
#define QUADBENCH_PLUGIN(...)                                                             \
  namespace {                                                                             \
  const std::vector<quadbench::plugin_detail::Law>& quadbench_plugin_laws() {             \
    static const std::vector<quadbench::plugin_detail::Law> laws{__VA_ARGS__};            \
    return laws;                                                                          \
  }                                                                                       \
  quadbench::Controller* quadbench_plugin_create(std::size_t law, const double* gains,    \
                                                 std::size_t n, char* error,              \
                                                 std::size_t error_size) {                \
    return quadbench::plugin_detail::create(quadbench_plugin_laws(), law, gains, n, error, \
                                            error_size);                                 \
  }                                                                                       \
  }                                                                                       \
  extern "C" __attribute__((visibility("default"))) const quadbench_plugin*               \
  quadbench_plugin_v1() {                                                                 \
    static const std::vector<quadbench_law_info> infos = [] {                             \
      std::vector<quadbench_law_info> v;                                                  \
      for (const auto& l : quadbench_plugin_laws()) v.push_back(l.info);                  \
      return v;                                                                           \
    }();                                                                                  \
    static const quadbench_plugin p{QUADBENCH_PLUGIN_API_VERSION, QUADBENCH_PLUGIN_ABI,   \
                                    infos.data(), infos.size(), &quadbench_plugin_create}; \
    return &p;                                                                            \
  }
