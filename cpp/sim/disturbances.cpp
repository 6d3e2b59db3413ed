#include "sim/disturbances.hpp"

#include <algorithm>
#include <cmath>

namespace quadbench {

DisturbanceSet::DisturbanceSet(const std::vector<DisturbanceSpec>& specs, double plant_mass,
                               double dt, std::uint64_t seed, const Reference* ref)
    : mass_(plant_mass), ref_(ref) {
  bool first_paper = true;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    Entry e;
    e.spec = specs[i];
    const std::uint64_t own = stream_seed(seed, 100 + i);
    switch (e.spec.kind) {
      case DisturbanceSpec::Kind::kPaper:
        e.stream = std::make_unique<Stream>(first_paper ? seed : own);
        first_paper = false;
        if (e.spec.draw == DrawMode::kOnce)
          e.r_once = {e.stream->uniform(), e.stream->uniform(), e.stream->uniform()};
        break;
      case DisturbanceSpec::Kind::kGust:
        e.gust = std::make_unique<DrydenGust>(e.spec.intensity, e.spec.length_scale, dt, own);
        break;
      default:
        break;
    }
    entries_.push_back(std::move(e));
  }
}

DisturbanceSample DisturbanceSet::sample(double t) {
  DisturbanceSample out;
  for (Entry& e : entries_) {
    const DisturbanceSpec& s = e.spec;
    switch (s.kind) {
      case DisturbanceSpec::Kind::kPaper: {
        if (s.amplitude == 0.0) break;  // as the paper's nominal: no draws at all
        const double a = s.amplitude * std::sin(s.frequency * t);
        Eigen::Vector3d r;
        if (s.draw == DrawMode::kPerAxisStep) {
          const double rx = e.stream->uniform(), ry = e.stream->uniform(),
                       rz = e.stream->uniform();
          r = {rx, ry, rz};
        } else if (s.draw == DrawMode::kSharedStep) {
          r.setConstant(e.stream->uniform());
        } else {
          r = e.r_once;
        }
        out.accel += a * r;
        break;
      }
      case DisturbanceSpec::Kind::kForce:
        out.accel += s.force / mass_;
        break;
      case DisturbanceSpec::Kind::kImpulse:
        if (t >= s.start && t < s.start + s.duration) out.accel += s.force / mass_;
        break;
      case DisturbanceSpec::Kind::kGust: {
        const Eigen::Vector3d air =
            ref_ ? Eigen::Vector3d(ref_->at(t).vel - s.mean_wind) : Eigen::Vector3d(-s.mean_wind);
        const double v = s.airspeed > 0.0 ? s.airspeed : std::max(air.norm(), s.min_airspeed);
        // The wind axes: u along the mean wind (horizontal), else along the path.
        Eigen::Vector2d u(s.mean_wind[0], s.mean_wind[1]);
        if (u.norm() == 0.0) u = Eigen::Vector2d(air[0], air[1]);
        u = u.norm() > 0.0 ? Eigen::Vector2d(u / u.norm()) : Eigen::Vector2d(1.0, 0.0);
        const Eigen::Vector3d g = e.gust->sample(v);  // (u, v, w)
        out.wind += s.mean_wind +
                    Eigen::Vector3d(u[0] * g[0] - u[1] * g[1], u[1] * g[0] + u[0] * g[1], g[2]);
        break;
      }
    }
  }
  return out;
}

}  // namespace quadbench
