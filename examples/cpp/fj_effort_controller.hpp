// An effort controller in the shape of a ros2_control controller
// (controller_interface::ControllerInterface), without ROS: the same
// life cycle (on_configure, on_activate, update) and the same loaned
// state and command interfaces, here plain named pointers to doubles that
// the "hardware" (main.cpp's plant) owns.
//
// Per joint j it claims two state interfaces, "<j>/position" (the link
// encoder) and "<j>/motor_position" (the motor encoder), and one command
// interface, "<j>/effort". Each joint's JointDrive (drive.hpp; parameters
// of the controller, as a real one would read them from ROS parameters)
// says in what units the hardware gives them: counts, gear ratio, signs,
// offsets, torque constant; update() converts the readings to q1 and x1
// (rad, link side) and the law's u (N·m at the gear output) to the drive's
// command. No velocity: the paper's law estimates both velocities with its
// observers.
#pragma once

#include "drive.hpp"
#include "fj.hpp"

#include <cstdio>
#include <string>
#include <vector>

namespace example {

enum class CallbackReturn { SUCCESS, FAILURE, ERROR };
enum class ReturnType { OK, ERROR };

// What hardware_interface::LoanedStateInterface / LoanedCommandInterface
// give a controller: a name and access to one double.
struct StateInterface {
    std::string name;
    const double* value;
    double get_value() const { return *value; }
};
struct CommandInterface {
    std::string name;
    double* value;
    void set_value(double v) { *value = v; }
};

class FjEffortController {
  public:
    // ros2_control: read parameters, allocate everything. Here the model
    // name, the joint names and each joint's drive (ROS parameters in a
    // real controller); no drives: the interfaces carry q1, x1 in rad and
    // take u in N·m.
    CallbackReturn on_configure(const std::string& model_name, const std::vector<std::string>& joints,
                                const std::vector<JointDrive>& drives = {}) {
        try {
            model_ = fj::Model(model_name);
            if (joints.size() != model_.joints()) {
                std::fprintf(stderr, "model %s has %zu joints, %zu joint names given\n", model_name.c_str(),
                             model_.joints(), joints.size());
                return CallbackReturn::ERROR;
            }
            if (!drives.empty() && drives.size() != joints.size()) {
                std::fprintf(stderr, "model %s has %zu joints, %zu drives given\n", model_name.c_str(),
                             model_.joints(), drives.size());
                return CallbackReturn::ERROR;
            }
            for (std::size_t i = 0; i < drives.size(); i++) {
                std::string why = drives[i].check();
                if (!why.empty()) {
                    std::fprintf(stderr, "drive of %s: %s\n", joints[i].c_str(), why.c_str());
                    return CallbackReturn::ERROR;
                }
            }
            controller_ = fj::make_controller(model_);
        } catch (const fj::Error& e) {
            std::fprintf(stderr, "on_configure: %s\n", e.what());
            return CallbackReturn::ERROR;
        }
        joints_ = joints;
        std::size_t n = joints.size();
        drives_ = drives.empty() ? std::vector<JointDrive>(n) : drives;
        q1_.assign(n, 0.0);
        x1_.assign(n, 0.0);
        u_.assign(n, 0.0);
        reference_.assign(FJ_REFERENCE_DERIVATIVES * n, 0.0);
        return CallbackReturn::SUCCESS;
    }

    // The interfaces the controller manager must loan us, in this order.
    std::vector<std::string> state_interface_names() const {
        std::vector<std::string> names;
        for (const auto& j : joints_) names.push_back(j + "/position");
        for (const auto& j : joints_) names.push_back(j + "/motor_position");
        return names;
    }
    std::vector<std::string> command_interface_names() const {
        std::vector<std::string> names;
        for (const auto& j : joints_) names.push_back(j + "/effort");
        return names;
    }
    void assign_interfaces(std::vector<StateInterface> state, std::vector<CommandInterface> command) {
        state_ = std::move(state);
        command_ = std::move(command);
    }

    // ros2_control: about to run. Starts the observers from the first
    // measurement (fj_controller_reset) with the reference at its start.
    CallbackReturn on_activate(double time) {
        if (state_.size() != 2 * joints_.size() || command_.size() != joints_.size()) {
            std::fprintf(stderr, "on_activate: interfaces not assigned\n");
            return CallbackReturn::ERROR;
        }
        start_time_ = time;
        read_state();
        FjStatus s = model_.reference(0.0, reference_);
        if (s == FJ_STATUS_OK) {
            s = fj_controller_reset(controller_.get(), q1_.data(), x1_.data(), reference_.data(), q1_.size());
        }
        if (s != FJ_STATUS_OK) {
            std::fprintf(stderr, "on_activate: %s\n", fj_last_error());
            return CallbackReturn::ERROR;
        }
        return CallbackReturn::SUCCESS;
    }

    // ros2_control's real-time update: read the state interfaces, sample the
    // reference at this time, step the law over `period` seconds (u held
    // until the next update), write the effort commands. No allocation, no
    // exception; on error the commands are left as they were.
    ReturnType update(double time, double period) {
        read_state();
        FjStatus s = model_.reference(time - start_time_, reference_);
        if (s == FJ_STATUS_OK) {
            s = fj_controller_step(controller_.get(), period, q1_.data(), x1_.data(), reference_.data(), u_.data(),
                                   u_.size());
        }
        if (s != FJ_STATUS_OK) {
            last_status_ = s;
            return ReturnType::ERROR;
        }
        for (std::size_t i = 0; i < command_.size(); i++) command_[i].set_value(drives_[i].command(u_[i]));
        return ReturnType::OK;
    }

    FjStatus last_status() const { return last_status_; }
    const fj::Model& model() const { return model_; }
    // The reference position of joint i sampled by the last update.
    double q1d(std::size_t i) const { return reference_[i]; }
    // Joint i's link and motor positions (rad, link side) and the law's
    // torque u (N·m, link side) of the last update, before the drive's
    // conversion to its command.
    double q1(std::size_t i) const { return q1_[i]; }
    double x1(std::size_t i) const { return x1_[i]; }
    double u(std::size_t i) const { return u_[i]; }

  private:
    void read_state() {
        std::size_t n = joints_.size();
        for (std::size_t i = 0; i < n; i++) {
            q1_[i] = drives_[i].q1(state_[i].get_value());
            x1_[i] = drives_[i].x1(state_[n + i].get_value());
        }
    }

    fj::Model model_;
    fj::ControllerPtr controller_;
    std::vector<std::string> joints_;
    std::vector<JointDrive> drives_;
    std::vector<StateInterface> state_;
    std::vector<CommandInterface> command_;
    std::vector<double> q1_, x1_, u_, reference_;
    double start_time_ = 0.0;
    FjStatus last_status_ = FJ_STATUS_OK;
};

}  // namespace example
