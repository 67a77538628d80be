#pragma once
// Materials: a homogeneous base (E, nu, rho) and per-region overrides, last match wins.
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "freeform/core/error.hpp"
#include "freeform/core/types.hpp"
#include "freeform/geometry/region.hpp"

namespace freeform::material {

struct Material {
  double youngs = 1e6;    ///< E (Pa)
  double poisson = 0.45;  ///< nu, in (-1, 0.5)
  double density = 1000;  ///< rho (kg/m^3)

  double mu() const { return youngs / (2 * (1 + poisson)); }
  double lambda() const { return youngs * poisson / ((1 + poisson) * (1 - 2 * poisson)); }
};

/// Throws freeform::Error naming `where`.E, .nu or .rho (a setting's key) when a value is out of range.
inline void validate(const Material& m, const std::string& where) {
  require(std::isfinite(m.youngs) && m.youngs > 0,
          where + ".E (Young's modulus) must be > 0 Pa (got " + std::to_string(m.youngs) + ")");
  require(std::isfinite(m.poisson) && m.poisson > -1 && m.poisson < 0.5,
          where + ".nu (Poisson's ratio) must lie in (-1, 0.5) (got " + std::to_string(m.poisson) + ")");
  require(std::isfinite(m.density) && m.density > 0,
          where + ".rho (density) must be > 0 kg/m^3 (got " + std::to_string(m.density) + ")");
}

/// A region whose material differs from the base: fields left empty keep the base value.
struct MaterialOverride {
  geometry::Region region;
  std::optional<double> youngs, poisson, density;
};

/// Per-point material values: density (Q), lame (Q x 2: lambda, mu).
struct PointMaterials {
  VectorX density;
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> lame;
};

/// `m` with every override whose region contains x applied, in order (the last wins).
inline Material overridden(Material m, const std::vector<MaterialOverride>& overrides, const Eigen::Vector3d& x) {
  for (const auto& o : overrides)
    if (o.region.contains(x)) {
      if (o.youngs) m.youngs = *o.youngs;
      if (o.poisson) m.poisson = *o.poisson;
      if (o.density) m.density = *o.density;
    }
  return m;
}

/// Row q of `out` from m.
inline void store(PointMaterials& out, long q, const Material& m) {
  out.density(q) = m.density;
  out.lame(q, 0) = m.lambda();
  out.lame(q, 1) = m.mu();
}

inline PointMaterials assign_materials(const Points& points, const Material& base,
                                       const std::vector<MaterialOverride>& overrides) {
  PointMaterials out;
  out.density.resize(points.rows());
  out.lame.resize(points.rows(), 2);
  for (long q = 0; q < points.rows(); ++q) store(out, q, overridden(base, overrides, points.row(q).transpose()));
  return out;
}

}  // namespace freeform::material
