// The lid free to tilt in the shear test (box.lid_tilt, geometry/servo.hpp
// TiltServo) on the tiny Enschede sample: a free lid carries (nearly) no
// moment while it is within its seat, a level one carries the sample's; the
// tilt stays within lid_max_tilt; the run passes its energy bound with the
// turning lid's work counted; the level lid's run is the one without the key;
// two threads give the one-thread run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "study/io/shear_case.hpp"
#include "study/protocol/direct_shear.hpp"
#include "tiny_enschede.hpp"

namespace shearlab {
namespace {

ShearResult run(const nlohmann::json& d) {
    ShearRunOptions o;
    o.quiet = true;
    return run_direct_shear(read_shear_case(d, "tiny_enschede.json"), o);
}

TEST(LidTiltShear, AFreeLidShedsTheMomentALevelLidCarries) {
    nlohmann::json d = test::tiny_enschede_case(0.003);
    const ShearResult level = run(d);
    d["box"]["lid_tilt"] = 0.0;
    const ShearResult zero = run(d);
    d["box"]["lid_tilt"] = 1.0;
    d["box"]["lid_max_tilt"] = 0.1;
    const ShearResult free = run(d);
    // lid_tilt 0 is the case without the key, bit for bit
    ASSERT_EQ(level.curve.size(), zero.curve.size());
    for (std::size_t k = 0; k < level.curve.size(); ++k) {
        EXPECT_EQ(level.curve[k].shear_force, zero.curve[k].shear_force);
        EXPECT_EQ(level.curve[k].lid_tilt, 0.0);
    }
    // Mean |moment| over the records after the first 0.5 mm (the moment of
    // the level lid builds up with the shear): the free lid's is the servo's
    // lag behind a moment that changes as the sample shears, which must be a
    // small part of what the level lid carries: below 0.2 (0.12 measured on
    // this sample, whose largest tilt is 0.018 rad).
    double m_level = 0.0, m_free = 0.0, tilt_max = 0.0;
    int n = 0;
    for (std::size_t k = 0; k < free.curve.size(); ++k) {
        tilt_max = std::max(tilt_max, std::abs(free.curve[k].lid_tilt));
        if (free.curve[k].displacement < 0.5e-3) continue;
        m_level += std::abs(level.curve[k].lid_tilt_moment);
        m_free += std::abs(free.curve[k].lid_tilt_moment);
        ++n;
    }
    ASSERT_GT(n, 10);
    RecordProperty("moment_ratio_free_to_level", std::to_string(m_free / m_level));
    RecordProperty("largest_tilt_rad", std::to_string(tilt_max));
    EXPECT_GT(m_level / n, 0.05) << "the level lid should carry a moment (N m) on this sample";
    EXPECT_LT(m_free, 0.2 * m_level);
    EXPECT_GT(tilt_max, 1e-3) << "the free lid did not turn";
    EXPECT_LE(tilt_max, 0.1 + 1e-12);
    // a real change of the test, not of its bookkeeping
    EXPECT_NE(free.curve.back().shear_force, level.curve.back().shear_force);

    // the free lid's run on two threads (the shear stage threaded on this
    // small sample) is the one-thread run, bit for bit
    ShearRunOptions o2;
    o2.quiet = true;
    o2.threads = 2;
    o2.shear_parallel_threshold = 0;
    const ShearResult two = run_direct_shear(read_shear_case(d, "tiny_enschede.json"), o2);
    ASSERT_EQ(two.curve.size(), free.curve.size());
    for (std::size_t k = 0; k < free.curve.size(); ++k) {
        EXPECT_EQ(two.curve[k].shear_force, free.curve[k].shear_force) << k;
        EXPECT_EQ(two.curve[k].lid_tilt, free.curve[k].lid_tilt) << k;
    }
}

}  // namespace
}  // namespace shearlab
