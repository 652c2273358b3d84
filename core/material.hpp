// Named materials and per-pair interaction properties.
//
// A material is what a body is made of (shear modulus G in Pa, Poisson ratio nu,
// density rho in kg/m^3); an interaction is what two materials do when they
// touch (restitution e, static friction mu_s, rolling friction mu_r, ...).
// Walls have materials too, so particle-wall properties are interactions like
// any other. Young's modulus follows from E = 2 G (1 + nu).
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace shearlab {

struct Material {
    std::string name;
    double shear_modulus = 0.0;   // G, Pa
    double poisson_ratio = 0.0;   // nu, -
    double density = 0.0;         // rho, kg/m^3
    [[nodiscard]] double youngs_modulus() const { return 2.0 * shear_modulus * (1.0 + poisson_ratio); }
};

struct InteractionProps {
    double restitution = 0.5;        // e, (0, 1]
    double friction = 0.5;           // mu_s, >= 0
    double rolling_friction = 0.0;   // mu_r, >= 0 (dimensionless, torque = mu_r Fn R)
    double rolling_damping = 0.0;    // eta_r in [0, 1], the EPSD rolling dashpot's damping ratio (contact/rolling.hpp)
    double normal_stiffness = 0.0;   // k_n, N/m, linear normal law only
    double tangential_stiffness = 0.0;  // k_t, N/m, linear tangential law only
};

// A symmetric table of interactions over the material list.
class MaterialTable {
public:
    int add(const Material& m);  // returns the index; throws on duplicate name
    void set_interaction(int a, int b, const InteractionProps& p);
    [[nodiscard]] int index(const std::string& name) const;  // -1 when absent
    [[nodiscard]] const Material& material(int i) const { return materials_.at(static_cast<std::size_t>(i)); }
    [[nodiscard]] int size() const { return static_cast<int>(materials_.size()); }
    [[nodiscard]] bool has_interaction(int a, int b) const;
    [[nodiscard]] const InteractionProps& interaction(int a, int b) const;  // throws when not set

private:
    std::vector<Material> materials_;
    std::vector<std::optional<InteractionProps>> pairs_;  // size n*n, symmetric
    [[nodiscard]] std::size_t slot(int a, int b) const;
};

}  // namespace shearlab
