// Runtime selection of a contact law by JSON keywords. The table in
// registry.cpp is the one place that lists the compiled combinations (after
// LAMMPS gran_sub_mod_register.cpp): adding a law means adding a row there.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/contact_model.hpp"

namespace shearlab {

struct LawSpec {
    std::string normal = "hertz";       // hertz | linear
    std::string tangential = "mindlin"; // mindlin | linear
    std::string rolling = "none";       // none | constant_torque | epsd
};

// Throws std::invalid_argument listing the valid combinations when unknown.
[[nodiscard]] std::unique_ptr<ContactModel> make_contact_model(const LawSpec& spec);
[[nodiscard]] std::vector<LawSpec> registered_laws();

}  // namespace shearlab
