// The tiny sample of the calibration tests: the Enschede square box with
// about 150 spheres of 3-3.75 mm (~2 s a run), 300 N, 0.1 mm records over
// `travel` m. Shared by the DEM calibration, shard and explain tests.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "study/io/json_reader.hpp"

namespace shearlab::test {

inline nlohmann::json tiny_enschede_case(double travel) {
    nlohmann::json d = load_json_file(std::string(SHEARLAB_DATA_DIR) + "/cases/enschede_sand.json");
    d["sample"]["radius"] = {{"distribution", "uniform"}, {"min", 3e-3}, {"max", 3.75e-3}};
    d["box"]["upper_ring_height"] = 0.025;  // room for the rough top of a bed of 9 mm spheres
    d["protocol"]["time_step"] = 1.5e-5;    // 0.28 of the Rayleigh step of a 3 mm sphere
    d["protocol"]["settle_speed"] = 1e-3;
    // settled at that step too (it is already 0.28 of the Rayleigh step): the
    // packings the tests' margins were measured on
    d["protocol"]["settle_rayleigh_fraction"] = 0.0;
    d["protocol"]["reequilibrate_time"] = 0.01;
    d["protocol"]["load_hold_time"] = 0.005;
    d["protocol"]["max_displacement"] = travel;
    d["protocol"]["record_every"] = 1e-4;
    d["protocol"]["normal_load"] = 300.0;
    d["protocol"]["shear_speed"] = 0.05;  // m/s: the case's speed when the tests' margins were measured
    return d;
}

}  // namespace shearlab::test
