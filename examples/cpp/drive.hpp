// How one joint's drive reports its two encoders and takes its command,
// and the conversion to and from what fj's law reads and writes (all on
// the link side of the gear, docs/model-format.md "Units and conventions"):
//
//   q1 [rad]  = link_sign  * (link_counts  - link_offset)  * 2π / link_counts_per_rev
//   x1 [rad]  = motor_sign * (motor_counts - motor_offset) * 2π / (motor_counts_per_rev * gear_ratio)
//   command   = motor_sign * u / (gear_ratio * torque_constant)
//
// gear_ratio N is motor turns per link turn, so x1 is the motor angle / N
// and u (torque at the gear output) is N times the motor torque (an ideal
// gear: with efficiency η the motor needs u / (N η)). The signs say whether
// an encoder counts up when the joint turns positive (fj's direction: the
// model's joint axis); one motor_sign serves the motor encoder and the
// command, as a drive's positive torque turns its motor the way its encoder
// counts up. The offsets are the readings at q1 = 0 and x1 = 0; the motor
// offset must make x1 = q1 where the spring is unloaded (README.md here:
// calibrating it). torque_constant is the motor torque per unit of command:
// N·m/A for a current command, 1 for a torque command in N·m.
//
// The defaults are the identity: interfaces that already carry q1, x1 in
// rad and take u in N·m (counts per rev 2π, gear 1, signs +1, offsets 0,
// torque constant 1; every factor is then exactly 1.0).
#pragma once

#include <cmath>
#include <string>

namespace example {

constexpr double kTwoPi = 6.283185307179586476925286766559;

struct JointDrive {
    double link_counts_per_rev = kTwoPi;   // link encoder counts per link turn
    double motor_counts_per_rev = kTwoPi;  // motor encoder counts per motor turn
    double gear_ratio = 1.0;               // N: motor turns per link turn
    double link_sign = 1.0;                // +1 or -1
    double motor_sign = 1.0;               // +1 or -1 (encoder and command)
    double link_offset = 0.0;              // link counts at q1 = 0
    double motor_offset = 0.0;             // motor counts at x1 = 0
    double torque_constant = 1.0;          // motor N·m per unit of command

    // Empty when the parameters are usable, else what is wrong.
    std::string check() const {
        auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
        auto sign = [](double v) { return v == 1.0 || v == -1.0; };
        if (!positive(link_counts_per_rev)) return "link_counts_per_rev must be a finite number > 0";
        if (!positive(motor_counts_per_rev)) return "motor_counts_per_rev must be a finite number > 0";
        if (!positive(gear_ratio)) return "gear_ratio must be a finite number > 0";
        if (!sign(link_sign)) return "link_sign must be +1 or -1";
        if (!sign(motor_sign)) return "motor_sign must be +1 or -1";
        if (!std::isfinite(link_offset)) return "link_offset must be finite";
        if (!std::isfinite(motor_offset)) return "motor_offset must be finite";
        if (!positive(torque_constant)) return "torque_constant must be a finite number > 0";
        return "";
    }

    // Link side, what the controller calls (no allocation, no exception).
    double q1(double link_counts) const { return link_sign * (link_counts - link_offset) * (kTwoPi / link_counts_per_rev); }
    double x1(double motor_counts) const {
        return motor_sign * (motor_counts - motor_offset) * (kTwoPi / (motor_counts_per_rev * gear_ratio));
    }
    double command(double u) const { return motor_sign * u * (1.0 / (gear_ratio * torque_constant)); }

    // The inverses, what a drive does (the example's simulated hardware):
    // the encoder readings of a joint at q1, x1 (not rounded) and the
    // link-side torque a command gives.
    double link_counts(double q1) const { return link_offset + link_sign * q1 * (link_counts_per_rev / kTwoPi); }
    double motor_counts(double x1) const {
        return motor_offset + motor_sign * x1 * (motor_counts_per_rev * gear_ratio / kTwoPi);
    }
    double u(double command) const { return motor_sign * command * (gear_ratio * torque_constant); }
};

}  // namespace example
