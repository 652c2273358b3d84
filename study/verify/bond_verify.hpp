// Bond verification cases for `shearlab verify` (rows as in study/verify/verify.hpp):
// two bonded spheres driven at constant rates through the full Simulation and
// a relaxed cantilever of bonded spheres, against the analytic answers of
// bond/parallel_bond.hpp and beam theory for the chain. tests/physics/
// test_bond_verify.cpp asserts every row, so the table and the tests agree.
//
//   bond_pull       F = Sn A delta; break time sigma_max/(Sn u) within one step
//   bond_slide      |Ft| = St A delta; break time tau_max/(St u)
//   bond_twist      Mn = St J theta; break time tau_max/(St R_B w)
//   bond_bend       Mt = Sn J/2 theta; break time sigma_max/(Sn R_B w)
//   bond_pull_bend  break time sigma_max/(Sn (u + R_B w))
//   bond_rigid_rotation  max bond load / load at the strength after 1.1 turns of
//                   a bonded cube (0 analytic; scale = the load at 5 MPa)
//   bond_cantilever tip deflection F L^3/(3EI)(1 - 1/(4N^2)) + N F/(St A), tip
//                   rotation F L^2/(2EI), extension P L/EA, twist T L/GJ with
//                   EI = Sn J/2 h, EA = Sn A h, GJ = St J h (N = 5 bonds of length h)
// Break-time rows: relative error = |t - t*| / dt (one step = 1.0, tolerance 1).
#pragma once

#include <vector>

#include "study/verify/verify.hpp"

namespace shearlab {

[[nodiscard]] std::vector<VerifyRow> case_bond_two_spheres();
[[nodiscard]] std::vector<VerifyRow> case_bond_rigid_rotation();
[[nodiscard]] std::vector<VerifyRow> case_bond_cantilever();

}  // namespace shearlab
