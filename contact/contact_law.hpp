// A contact law assembled from sub-models, called in the LAMMPS order
// (granular_model.cpp::calculate_forces): normal -> damping -> Fn,crit ->
// tangential -> rolling. Each part is a stateless struct with a nested Params
// (precomputed per material pair by `mix`) and, where it keeps one, a History
// that lives with the contact. A new law is a new combination; the core and
// the pair kernel do not change.
#pragma once

#include <algorithm>
#include <concepts>

#include "contact/contact_geometry.hpp"
#include "contact/hertz_normal.hpp"
#include "contact/mindlin_tangential.hpp"
#include "contact/restitution_damping.hpp"
#include "contact/rolling.hpp"

namespace shearlab {

template <class N>
concept NormalModel = requires(const ContactGeometry& g, const typename N::Params& p, const PairInput& in) {
    { N::evaluate(g, p) } -> std::same_as<NormalOut>;
    { N::mix(in) } -> std::same_as<typename N::Params>;
    { N::damping_factor } -> std::convertible_to<double>;
};

template <class T>
concept TangentialModel = requires(const ContactGeometry& g, const typename T::Params& p,
                                   const RestitutionDamping::Params& d, const NormalOut& nf, typename T::History& h) {
    { T::evaluate(g, p, d, nf, h, 1.0, 1.0) } -> std::same_as<Vec3>;
};

template <class R>
concept RollingModel = requires(const ContactGeometry& g, const typename R::Params& p, const NormalOut& nf,
                                typename R::History& h) {
    { R::evaluate(g, p, nf, h, 1.0, 1.0) } -> std::same_as<RollingTorque>;
};

template <NormalModel Normal, TangentialModel Tangential, RollingModel Rolling>
struct ContactLaw {
    using NormalT = Normal;
    using TangentialT = Tangential;
    using RollingT = Rolling;
    struct Params {
        typename Normal::Params normal;
        RestitutionDamping::Params damping;
        typename Tangential::Params tangential;
        typename Rolling::Params rolling;
    };
    struct History {
        typename Tangential::History tangential;
        [[no_unique_address]] typename Rolling::History rolling;
    };

    [[nodiscard]] static Params mix(const PairInput& in) {
        return {Normal::mix(in), RestitutionDamping::mix(in, Normal::damping_factor), Tangential::mix(in),
                Rolling::mix(in)};
    }

    [[nodiscard]] static ContactForce evaluate(const ContactGeometry& g, const Params& p, History& h, double dt) {
        const NormalOut nf = Normal::evaluate(g, p.normal);
        const double c_n = RestitutionDamping::coefficient(p.damping, nf.stiffness, g.m_eff);
        ContactForce out;
        out.fn = nf.force - c_n * g.vn;
        out.kn = nf.stiffness;
        // The Coulomb and rolling limits use the total normal force; a contact
        // that pulls (damping while separating) has no friction capacity.
        const double fn_crit = std::max(out.fn, 0.0);
        const Vec3 ft = Tangential::evaluate(g, p.tangential, p.damping, nf, h.tangential, fn_crit, dt);
        out.f = out.fn * g.n + ft;
        const Vec3 nxft = g.n.cross(ft);
        out.torque_i = -g.lever_i * nxft;
        out.torque_j = -g.lever_j * nxft;
        const RollingTorque rt = Rolling::evaluate(g, p.rolling, nf, h.rolling, fn_crit, dt);
        out.torque_i += rt.on_i;
        out.torque_j += rt.on_j;
        return out;
    }
};

using HertzMindlin = ContactLaw<HertzNormal, MindlinTangential, NoRolling>;

}  // namespace shearlab
