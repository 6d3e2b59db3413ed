#include "scenario_setup.hpp"

#include <pybind11/stl.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "sim/paths.hpp"

namespace py = pybind11;

namespace quadbench {

namespace {

constexpr double kPi = 3.141592653589793;

[[noreturn]] void bad(const std::string& msg) { throw std::invalid_argument(msg); }

py::dict section(const py::dict& d, const char* key) {
  if (!d.contains(key)) bad(std::string("scenario: missing section [") + key + "]");
  return d[key].cast<py::dict>();
}

double num(const py::dict& d, const char* key) { return d[key].cast<double>(); }

Eigen::Vector3d vec3(const py::handle& v) {
  const auto x = v.cast<std::vector<double>>();
  if (x.size() != 3) bad("scenario: expected 3 values");
  return {x[0], x[1], x[2]};
}

// A whole number of steps dt in `seconds`, or an error naming the key.
long whole_steps(double seconds, double dt, const char* key) {
  const double n = seconds / dt;
  if (std::abs(n - std::round(n)) > 1e-9 * std::max(1.0, n))
    bad(std::string("scenario: ") + key + " = " + std::to_string(seconds) +
        " s is not a whole number of steps dt = " + std::to_string(dt) + " s");
  return std::lround(n);
}

// The vehicle's values that [plant] and [model] share: mass, inertia, arm, rotor constants.
QuadParams read_vehicle(const py::dict& d) {
  QuadParams p;
  p.m = num(d, "mass");
  p.Jxx = num(d, "Jxx");
  p.Jyy = num(d, "Jyy");
  p.Jzz = num(d, "Jzz");
  p.l = num(d, "arm");
  p.kt = num(d, "kt");
  p.km = num(d, "km");
  p.Jr = num(d, "Jr");
  return p;
}

void read_plant(const py::dict& plant, double dt, Scenario& sc) {
  sc.plant = read_vehicle(plant);
  sc.plant_mass = sc.plant.m;
  sc.extras.motor_tau = num(plant, "motor_time_constant");
  if (sc.extras.motor_tau > 0.0 && sc.extras.motor_tau < dt)
    bad("scenario: plant.motor_time_constant = " + std::to_string(sc.extras.motor_tau) +
        " s is not allowed at dt = " + std::to_string(dt) +
        " s; allowed: 0 (rotors follow at once) or at least one step (RK4 does not resolve a "
        "faster lag)");
  sc.extras.drag = vec3(plant["linear_drag"]);
  sc.extras.rigid_body = plant.contains("model") && plant["model"].cast<std::string>() == "rigid_body";
}

void read_disturbances(const py::list& list, Scenario& sc) {
  for (const auto& item : list) {
    const py::dict d = item.cast<py::dict>();
    const std::string kind = d["kind"].cast<std::string>();
    DisturbanceSpec s;
    if (kind == "paper") {
      s.kind = DisturbanceSpec::Kind::kPaper;
      s.amplitude = num(d, "amplitude");
      s.frequency = num(d, "frequency");
      const std::string draw = d["draw"].cast<std::string>();
      s.draw = draw == "once"          ? DrawMode::kOnce
               : draw == "shared-step" ? DrawMode::kSharedStep
                                       : DrawMode::kPerAxisStep;
    } else if (kind == "force") {
      s.kind = DisturbanceSpec::Kind::kForce;
      s.force = vec3(d["force"]);
    } else if (kind == "impulse") {
      s.kind = DisturbanceSpec::Kind::kImpulse;
      s.force = vec3(d["force"]);
      s.start = num(d, "start");
      s.duration = num(d, "duration");
    } else if (kind == "gust") {
      s.kind = DisturbanceSpec::Kind::kGust;
      s.intensity = vec3(d["intensity"]);
      s.length_scale = vec3(d["length_scale"]);
      s.airspeed = py::isinstance<py::str>(d["airspeed"]) ? 0.0 : num(d, "airspeed");  // 0: path
      s.min_airspeed = num(d, "min_airspeed");
      s.mean_wind = vec3(d["mean_wind"]);
    } else {
      bad("scenario: unknown disturbance kind '" + kind + "'");
    }
    sc.disturbances.push_back(s);
  }
  // The paper's one disturbance, drawn per axis and step, is the plain loop's own:
  // kept in the legacy fields, the paper's scenarios run exactly as they always have.
  if (sc.disturbances.size() == 1 && sc.disturbances[0].kind == DisturbanceSpec::Kind::kPaper &&
      sc.disturbances[0].draw == DrawMode::kPerAxisStep) {
    sc.dist_amplitude = sc.disturbances[0].amplitude;
    sc.dist_frequency = sc.disturbances[0].frequency;
    sc.disturbances.clear();
  }
}

void read_sensors(const py::dict& s, double dt, double duration, SensorConfig& out) {
  const char* groups[4][2] = {{"position_noise", "position_bias"},
                              {"attitude_noise", "attitude_bias"},
                              {"velocity_noise", "velocity_bias"},
                              {"rate_noise", "rate_bias"}};
  for (int g = 0; g < 4; ++g) {
    out.noise_std.segment<3>(3 * g) = vec3(s[groups[g][0]]);
    out.bias.segment<3>(3 * g) = vec3(s[groups[g][1]]);
  }
  // The groups' timing: [sensors.position] and [sensors.imu], each key it leaves out
  // taken from [sensors] (pyquad.scenarios has resolved every value; "none": every step).
  auto timing = [&](const char* group, SensorTiming& t) {
    const py::dict g = s[group].cast<py::dict>();
    const std::string where = std::string("sensors.") + group;
    const double delay = num(g, "delay");
    t.delay_steps = whole_steps(delay, dt, (where + ".delay").c_str());
    if (delay >= duration) bad("scenario: " + where + ".delay must be shorter than the run");
    t.sample_steps = 1;
    if (!py::isinstance<py::str>(g["sample_rate"]))
      t.sample_steps =
          std::max(1L, whole_steps(1.0 / num(g, "sample_rate"), dt, (where + " 1/sample_rate").c_str()));
  };
  timing("position", out.position);
  timing("imu", out.imu);
}

// A spiral, circle or lemniscate; flown from rest over trajectory.ramp seconds if > 0.
std::shared_ptr<const Reference> ramped(const py::dict& t, std::shared_ptr<const Reference> ref) {
  const double ramp = t.contains("ramp") ? num(t, "ramp") : 0.0;
  if (!std::isfinite(ramp) || ramp < 0.0)
    bad("scenario: trajectory.ramp = " + std::to_string(ramp) +
        " s is not allowed; allowed: 0 <= ramp <= 3600 s (0: none)");
  if (ramp == 0.0) return ref;
  return std::make_shared<RampedReference>(std::move(ref), ramp);
}

std::shared_ptr<const Reference> read_trajectory(const py::dict& t) {
  const std::string kind = t["kind"].cast<std::string>();
  if (kind == "spiral")
    return ramped(t, std::make_shared<SpiralReference>(num(t, "radius"), num(t, "omega"),
                                                       num(t, "climb")));
  if (kind == "hover") return std::make_shared<HoverReference>(vec3(t["position"]), num(t, "yaw"));
  if (kind == "circle")
    return ramped(t, std::make_shared<CircleReference>(num(t, "radius"), num(t, "omega"),
                                                       num(t, "height")));
  if (kind == "lemniscate")
    return ramped(t, std::make_shared<LemniscateReference>(num(t, "size"), num(t, "omega"),
                                                           num(t, "height")));
  if (kind == "step") {
    SetPoint start{0.0, vec3(t["start"]), 0.0};
    std::vector<SetPoint> steps;
    for (const auto& item : t["steps"].cast<py::list>()) {
      const py::dict d = item.cast<py::dict>();
      steps.push_back({num(d, "t"), vec3(d["position"]), num(d, "yaw")});
    }
    return std::make_shared<StepReference>(start, steps);
  }
  if (kind == "waypoints") {
    std::vector<std::array<double, 5>> rows;
    for (const auto& row : t["points"].cast<py::list>()) {
      const auto v = row.cast<std::vector<double>>();
      if (v.size() != 5) bad("scenario: a waypoint needs t, x, y, z, psi");
      rows.push_back({v[0], v[1], v[2], v[3], v[4]});
    }
    if (rows.size() < 2) bad("scenario: waypoints need at least 2 points");
    return std::make_shared<WaypointReference>(rows);
  }
  bad("scenario: unknown trajectory kind '" + kind + "'");
}

}  // namespace

ScenarioSetup scenario_setup(const py::object& scenario, double duration, double dt,
                             std::uint64_t seed, double max_rotor_speed, double itse_threshold) {
  ScenarioSetup out;
  SimConfig& cfg = out.config;
  cfg.duration = duration;
  cfg.dt = dt;
  cfg.itse_threshold = itse_threshold;
  validate(cfg);  // the run's length first: the scenario's steps are counted in it
  Scenario& sc = out.scenario;
  if (py::isinstance<py::str>(scenario)) {
    sc = make_scenario(scenario.cast<std::string>(), seed);
    out.reference = std::make_shared<SpiralReference>();
  } else {
    const py::dict d = scenario.cast<py::dict>();
    sc.name = d.contains("name") ? d["name"].cast<std::string>() : "scenario";
    sc.seed = seed;
    read_plant(section(d, "plant"), dt, sc);
    cfg.params = read_vehicle(section(d, "model"));
    // A model other than Table 1 (its mass aside) needs the featured loop, whose plant is
    // the scenario's own: the plain loop flies Table 1 for both.
    const QuadParams table1;
    sc.custom_model = cfg.params.Jxx != table1.Jxx || cfg.params.Jyy != table1.Jyy ||
                      cfg.params.Jzz != table1.Jzz || cfg.params.l != table1.l ||
                      cfg.params.kt != table1.kt || cfg.params.km != table1.km ||
                      cfg.params.Jr != table1.Jr;
    read_disturbances(d["disturbance"].cast<py::list>(), sc);
    read_sensors(section(d, "sensors"), dt, duration, sc.sensors);
    const py::dict readings = section(d, "readings");
    cfg.exact_position_rates = readings["position_derivative"].cast<std::string>() == "exact";
    cfg.corner_scale = readings["corner_unit"].cast<std::string>() == "Hz" ? 2.0 * kPi : 1.0;
    cfg.outer.tilt_limit = num(readings, "tilt_limit") * kPi / 180.0;
    cfg.outer.thrust_floor = num(readings, "thrust_floor");
    out.reference = read_trajectory(section(d, "trajectory"));
    const py::dict initial = section(d, "initial");
    if (!initial["state"].is_none()) {
      const auto v = initial["state"].cast<std::vector<double>>();
      if (v.size() != 12) bad("scenario: initial.state needs 12 values");
      for (int i = 0; i < 12; ++i) cfg.initial_state[i] = v[i];
    } else {  // at rest at the trajectory's start
      const ReferenceSample r0 = out.reference->at(0.0);
      cfg.initial_state.setZero();
      cfg.initial_state.head<3>() = r0.pos;
      cfg.initial_state[5] = r0.psi;
    }
  }
  if (std::isnan(max_rotor_speed) || max_rotor_speed <= 0.0)
    bad("max_rotor_speed: " + std::to_string(max_rotor_speed) +
        " is not allowed; allowed: a speed > 0 rad/s, or None for no limit");
  sc.max_rotor_speed = max_rotor_speed;
  validate(sc);
  validate(cfg);
  return out;
}

}  // namespace quadbench
