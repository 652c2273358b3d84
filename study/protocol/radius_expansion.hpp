// Sample preparation to a target solid fraction by radius expansion (the
// "radius expansion" of PFC: Itasca, PFC 3D manual, "Specimen genesis";
// Cundall & Strack 1979 grew their discs the same way), for
// /sample/preparation/method "radius_expansion":
//   1. N = round(phi_t A H / <V>) spheres (phi_t the target, A the box's plan
//      area, H the specimen height, <V> the distribution's mean sphere volume)
//      are drawn from the size distribution and placed by random sequential
//      insertion in the closed box (lid at H) at the reduced radii
//      lambda_0 r_i, lambda_0 = (0.25 / phi_t)^(1/3), where insertion cannot
//      jam (it jams near 0.38);
//   2. without gravity, with the preparation's friction (default 0) on every
//      contact and no rolling resistance, the radii are grown in stages,
//      r_i = lambda r_i0, each stage relaxed (Cundall local damping
//      `damping`) until every overlap is below max_overlap x the smaller
//      radius; after each stage the solid fraction phi of the interior (the
//      box shrunk by one largest diameter from every wall, bottom and lid,
//      where the walls do not thin the packing) is measured and the next
//      scale is lambda (phi_t / phi)^(1/3) (the fraction of fixed centres
//      grows as lambda^3), each stage moving lambda by at most 2 %;
//   3. when |phi - phi_t| <= tolerance / 2 the growth stops; the settling
//      friction is restored (the case's friction, or /protocol/settle_friction),
//      gravity turned on, and the sample comes to rest under the lid at H as a
//      gravity deposit does (max speed < settle_speed). The load stage then
//      replaces the lid by the servo, as for a gravity deposit. A packing
//      whose interior then differs from phi_t by more than the tolerance (a
//      frictionless settling collapses it) is refused.
// The count is kept and the radii scaled (lambda near 1, reported) rather
// than the radii kept and the count searched: the scale is continuous, so the
// target is met to the tolerance, where a count moves phi in steps of one
// sphere and would need one full preparation per trial.
// A target the distribution cannot reach (above its random close packing)
// jams: a stage whose overlaps do not relax within its time is refused with
// the fraction reached, never returned as a packing that missed its target.
#pragma once

#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/vec.hpp"
#include "study/io/scene_particles.hpp"
#include "study/io/shear_case.hpp"

namespace shearlab {

// The volume of a sphere (centre x, radius r) inside the axis-aligned box
// [lo, hi] (m^3): exact for a sphere wholly inside or outside; a cut sphere is
// integrated over z and x by the midpoint rule (128 x 128 cells, the y chord
// clipped exactly), relative error below 1e-3 of the sphere's volume.
[[nodiscard]] double sphere_volume_in_box(const Vec3& x, double r, const Vec3& lo, const Vec3& hi);

// The solid fraction of the spheres in [lo, hi]: the sum of their volumes in
// it over its volume (overlaps counted twice: they are below max_overlap).
[[nodiscard]] double solid_fraction_in_box(const std::vector<SphereRow>& rows, const Vec3& lo, const Vec3& hi);

// The interior of a case's box up to `height` where the solid fraction is
// measured: the box shrunk by `margin` from the side walls (a cylinder: the
// square inscribed in the circle shrunk by it), the bottom and the lid.
struct ControlBox {
    Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
};
[[nodiscard]] ControlBox interior_control_box(const ShearBoxSpec& box, double height, double margin);

// The particle count of a radius expansion (step 1).
[[nodiscard]] std::int64_t radius_expansion_count(const ShearCase& c);

// Steps 1-3 for the settling case `c`; returns the spheres at rest and records
// in `info` the preparation's result ("preparation": target and reached
// fractions, scale, stages, times, overlaps). Throws std::runtime_error naming
// the case file and /sample/preparation when the target is not reached.
[[nodiscard]] std::vector<SphereRow> prepare_by_radius_expansion(const ShearCase& c, bool quiet, nlohmann::json& info);

}  // namespace shearlab
