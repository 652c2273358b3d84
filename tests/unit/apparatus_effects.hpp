// The apparatus rows of the effect catalogue (study/calibration/effects.hpp),
// the candidates the selection tests try on fixed simulated curves.
#pragma once

#include <vector>

#include "study/calibration/effects.hpp"

namespace shearlab::test {

inline std::vector<const EffectDefinition*> apparatus() {
    std::vector<const EffectDefinition*> a;
    for (const EffectDefinition& e : effect_registry())
        if (e.site == EffectSite::apparatus) a.push_back(&e);
    return a;
}

}  // namespace shearlab::test
