// Checks drive.hpp's conversions against values worked out by hand, and
// that FjEffortController with a drive computes the same torque u as with
// interfaces in rad (the same arm state given as counts), and writes the
// drive's command for it. Prints "drive_check: ok" and exits 0, or names
// each failed check and exits 1.
#include "fj_effort_controller.hpp"

#include <cmath>
#include <cstdio>
#include <vector>

namespace {

int failures = 0;

void expect_near(double got, double want, double tolerance, const char* what) {
    if (!(std::fabs(got - want) <= tolerance)) {
        std::printf("drive_check: FAILED %s: got %.17g, want %.17g (tolerance %.1e)\n", what, got, want, tolerance);
        failures++;
    }
}

void expect(bool ok, const char* what) {
    if (!ok) {
        std::printf("drive_check: FAILED %s\n", what);
        failures++;
    }
}

constexpr double kPi = 3.141592653589793238462643383279;

}  // namespace

int main() {
    using example::JointDrive;

    // A 2^20-count link encoder counting against the joint, a 2^17-count
    // motor encoder behind a 100:1 gear, also reversed, offsets, and a
    // current command with 0.05 N·m/A.
    JointDrive d;
    d.link_counts_per_rev = 1048576.0;  // 2^20
    d.motor_counts_per_rev = 131072.0;  // 2^17
    d.gear_ratio = 100.0;
    d.link_sign = -1.0;
    d.motor_sign = -1.0;
    d.link_offset = 1000.0;
    d.motor_offset = -5.0e6;
    d.torque_constant = 0.05;
    expect(d.check().empty(), "the drive's parameters are accepted");

    // A quarter link turn forward: the link encoder counts 2^18 down from
    // its offset; the motor turns 25 times (100 · 1/4), 25 · 2^17 = 3276800
    // counts down from its offset.
    expect_near(d.q1(1000.0 - 262144.0), kPi / 2.0, 1e-15, "q1 of a quarter turn");
    expect_near(d.x1(-5.0e6 - 3276800.0), kPi / 2.0, 1e-15, "x1 of 25 motor turns behind 100:1");
    expect_near(d.q1(1000.0), 0.0, 0.0, "q1 at the link offset");
    expect_near(d.x1(-5.0e6), 0.0, 0.0, "x1 at the motor offset");
    // One motor count is 2π / (2^17 · 100) rad at the link side.
    expect_near(d.x1(-5.0e6 - 1.0), 2.0 * kPi / (131072.0 * 100.0), 1e-22, "x1 of one motor count");
    // u = 10 N·m at the gear output is 0.1 N·m at the motor, 2 A, reversed.
    expect_near(d.command(10.0), -2.0, 1e-15, "current for 10 N·m");
    expect_near(d.u(-2.0), 10.0, 1e-14, "torque of -2 A");
    for (double q : {-3.0, -0.4, 0.0, 0.25, 2.9}) {
        expect_near(d.q1(d.link_counts(q)), q, 1e-12, "link counts round trip");
        expect_near(d.x1(d.motor_counts(q)), q, 1e-12, "motor counts round trip");
        expect_near(d.command(d.u(q)), q, 1e-15, "command round trip");
    }

    // The identity drive changes nothing, bit for bit.
    JointDrive id;
    for (double v : {-1.2345678901234567, 0.0, 3.0e-9, 7.5}) {
        expect(id.q1(v) == v && id.x1(v) == v && id.command(v) == v && id.u(v) == v &&
                   id.link_counts(v) == v && id.motor_counts(v) == v,
               "the default drive is the identity");
    }

    // Bad parameters are refused with what is wrong.
    JointDrive bad = d;
    bad.link_sign = 0.5;
    expect(bad.check() == "link_sign must be +1 or -1", "a sign of 0.5 is refused");
    bad = d;
    bad.gear_ratio = 0.0;
    expect(bad.check() == "gear_ratio must be a finite number > 0", "a gear ratio of 0 is refused");
    bad = d;
    bad.motor_offset = NAN;
    expect(bad.check() == "motor_offset must be finite", "a NaN offset is refused");

    // The controller: two_link, the same state in rad and in counts, one
    // update each from the same reset; the torques agree and the drive's
    // controller writes the current for its torque.
    const std::vector<std::string> joints = {"joint1", "joint2"};
    JointDrive d2 = d;
    d2.link_sign = 1.0;
    d2.gear_ratio = 160.0;
    d2.link_offset = -77.0;
    const std::vector<JointDrive> drives = {d, d2};
    const std::vector<double> q1 = {0.3, -0.7}, x1 = {0.31, -0.69};
    std::vector<double> rad_state = {q1[0], q1[1], x1[0], x1[1]}, count_state(4), rad_effort(2), count_effort(2);
    for (std::size_t i = 0; i < 2; i++) {
        count_state[i] = drives[i].link_counts(q1[i]);
        count_state[2 + i] = drives[i].motor_counts(x1[i]);
    }
    example::FjEffortController in_rad, in_counts;
    auto wire = [&](example::FjEffortController& c, std::vector<double>& state, std::vector<double>& effort) {
        std::vector<example::StateInterface> s;
        for (std::size_t i = 0; i < 4; i++) s.push_back({"", &state[i]});
        std::vector<example::CommandInterface> k;
        for (std::size_t i = 0; i < 2; i++) k.push_back({"", &effort[i]});
        c.assign_interfaces(std::move(s), std::move(k));
    };
    expect(in_rad.on_configure("two_link", joints) == example::CallbackReturn::SUCCESS, "configure in rad");
    expect(in_counts.on_configure("two_link", joints, drives) == example::CallbackReturn::SUCCESS,
           "configure with drives");
    wire(in_rad, rad_state, rad_effort);
    wire(in_counts, count_state, count_effort);
    expect(in_rad.on_activate(0.0) == example::CallbackReturn::SUCCESS, "activate in rad");
    expect(in_counts.on_activate(0.0) == example::CallbackReturn::SUCCESS, "activate with drives");
    expect(in_rad.update(0.0, 1e-3) == example::ReturnType::OK, "update in rad");
    expect(in_counts.update(0.0, 1e-3) == example::ReturnType::OK, "update with drives");
    for (std::size_t i = 0; i < 2; i++) {
        expect_near(in_counts.q1(i), q1[i], 1e-12, "q1 read through the drive");
        expect_near(in_counts.x1(i), x1[i], 1e-12, "x1 read through the drive");
        const double u = in_rad.u(i);
        expect(u != 0.0, "the law gives a torque away from the reference");
        expect_near(in_counts.u(i), u, 1e-6 * std::fabs(u), "the same torque from counts");
        expect_near(rad_effort[i], u, 0.0, "in rad the effort is u");
        expect_near(count_effort[i], drives[i].motor_sign * u / (drives[i].gear_ratio * drives[i].torque_constant),
                    1e-6 * std::fabs(u), "with a drive the effort is its current");
    }
    // A drive with a bad parameter, or the wrong number, fails configure.
    std::vector<JointDrive> wrong = drives;
    wrong[1].motor_sign = 2.0;
    example::FjEffortController refused;
    expect(refused.on_configure("two_link", joints, wrong) == example::CallbackReturn::ERROR,
           "a bad drive fails configure");
    expect(refused.on_configure("two_link", joints, {d}) == example::CallbackReturn::ERROR,
           "one drive for two joints fails configure");

    if (failures == 0) {
        std::printf("drive_check: ok\n");
        return 0;
    }
    return 1;
}
