#include "core/material.hpp"

#include <stdexcept>

namespace shearlab {

int MaterialTable::add(const Material& m) {
    if (index(m.name) >= 0) throw std::invalid_argument("duplicate material name '" + m.name + "'");
    const auto n_old = materials_.size();
    materials_.push_back(m);
    const auto n = materials_.size();
    std::vector<std::optional<InteractionProps>> grown(n * n);
    for (std::size_t a = 0; a < n_old; ++a)
        for (std::size_t b = 0; b < n_old; ++b) grown[a * n + b] = pairs_[a * n_old + b];
    pairs_ = std::move(grown);
    return static_cast<int>(n - 1);
}

std::size_t MaterialTable::slot(int a, int b) const {
    const auto n = materials_.size();
    if (a < 0 || b < 0 || static_cast<std::size_t>(a) >= n || static_cast<std::size_t>(b) >= n)
        throw std::out_of_range("material index out of range");
    return static_cast<std::size_t>(a) * n + static_cast<std::size_t>(b);
}

void MaterialTable::set_interaction(int a, int b, const InteractionProps& p) {
    pairs_[slot(a, b)] = p;
    pairs_[slot(b, a)] = p;
}

int MaterialTable::index(const std::string& name) const {
    for (std::size_t i = 0; i < materials_.size(); ++i)
        if (materials_[i].name == name) return static_cast<int>(i);
    return -1;
}

bool MaterialTable::has_interaction(int a, int b) const { return pairs_[slot(a, b)].has_value(); }

const InteractionProps& MaterialTable::interaction(int a, int b) const {
    const auto& p = pairs_[slot(a, b)];
    if (!p)
        throw std::invalid_argument("no interaction defined between materials '" + material(a).name +
                                    "' and '" + material(b).name + "'");
    return *p;
}

}  // namespace shearlab
