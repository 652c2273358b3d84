#include "contact/registry.hpp"

#include <functional>
#include <stdexcept>

#include "contact/contact_law.hpp"
#include "contact/pair_kernel.hpp"

namespace shearlab {

namespace {

struct Entry {
    LawSpec spec;
    std::function<std::unique_ptr<ContactModel>()> create;
};

template <class N, class T, class R>
Entry entry() {
    LawSpec s{N::name, T::name, R::name};
    const std::string label = s.normal + "/" + s.tangential + "/" + s.rolling;
    return {s, [label] { return std::make_unique<PairKernel<ContactLaw<N, T, R>>>(label); }};
}

// The explicit table of compiled laws {normal, tangential, rolling}.
const std::vector<Entry>& table() {
    static const std::vector<Entry> t = {
        entry<HertzNormal, MindlinTangential, NoRolling>(),
        entry<HertzNormal, MindlinTangential, ConstantTorqueRolling>(),
        entry<HertzNormal, MindlinTangential, EpsdRolling>(),
        entry<LinearNormal, LinearTangential, NoRolling>(),
        entry<LinearNormal, LinearTangential, ConstantTorqueRolling>(),
        entry<LinearNormal, LinearTangential, EpsdRolling>(),
    };
    return t;
}

}  // namespace

std::unique_ptr<ContactModel> make_contact_model(const LawSpec& spec) {
    for (const auto& e : table())
        if (e.spec.normal == spec.normal && e.spec.tangential == spec.tangential && e.spec.rolling == spec.rolling)
            return e.create();
    std::string valid;
    for (const auto& e : table())
        valid += " {" + e.spec.normal + ", " + e.spec.tangential + ", " + e.spec.rolling + "}";
    throw std::invalid_argument("unknown contact law {normal: " + spec.normal + ", tangential: " + spec.tangential +
                                ", rolling: " + spec.rolling + "}; compiled laws are" + valid);
}

std::vector<LawSpec> registered_laws() {
    std::vector<LawSpec> out;
    for (const auto& e : table()) out.push_back(e.spec);
    return out;
}

}  // namespace shearlab
