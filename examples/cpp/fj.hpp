// A thin C++17 layer over fj.h: RAII handles and exceptions for the
// set-up calls (configure, activate), plain status codes for the
// real-time call (step), which must neither throw nor allocate.
#pragma once

#include "fj.h"

#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace fj {

// A failed set-up call: the status and the library's last-error message.
class Error : public std::runtime_error {
  public:
    Error(FjStatus status, const std::string& what)
        : std::runtime_error(what + ": " + fj_last_error()), status_(status) {}
    FjStatus status() const { return status_; }

  private:
    FjStatus status_;
};

inline void check(FjStatus s, const char* what) {
    if (s != FJ_STATUS_OK) {
        throw Error(s, what);
    }
}

// A compiled-in model (static in the library: nothing to free).
class Model {
  public:
    Model() = default;
    explicit Model(const std::string& name) {
        check(fj_model_find(name.c_str(), &model_), ("model '" + name + "'").c_str());
    }
    const FjModel* get() const { return model_; }
    std::size_t joints() const { return fj_model_joints(model_); }
    std::string name() const { return fj_model_name(model_); }
    // A constant (FJ_CONST_*): N doubles, or 6·N for the default gains.
    std::vector<double> constant(uint32_t which) const {
        std::size_t len = which == FJ_CONST_DEFAULT_GAINS ? FJ_GAIN_COUNT * joints() : joints();
        std::vector<double> out(len);
        check(fj_model_constant(model_, which, out.data(), out.size()), "fj_model_constant");
        return out;
    }
    double scenario_duration() const {
        double d = 0.0;
        check(fj_model_scenario_duration(model_, &d), "fj_model_scenario_duration");
        return d;
    }
    // The scenario's reference q1d and four derivatives at t into `out`
    // (5·N doubles). Real-time safe: no allocation, no exception.
    FjStatus reference(double t, std::vector<double>& out) const {
        return fj_model_reference(model_, t, out.data(), out.size());
    }

  private:
    const FjModel* model_ = nullptr;
};

struct ControllerDeleter {
    void operator()(FjController* c) const { fj_controller_destroy(c); }
};
struct PlantDeleter {
    void operator()(FjPlant* p) const { fj_plant_destroy(p); }
};
using ControllerPtr = std::unique_ptr<FjController, ControllerDeleter>;
using PlantPtr = std::unique_ptr<FjPlant, PlantDeleter>;

// The model's default gains (gains == nullptr) or 6·N given ones.
inline ControllerPtr make_controller(const Model& m, const std::vector<double>* gains = nullptr) {
    FjController* c = nullptr;
    check(fj_controller_create(m.get(), gains ? gains->data() : nullptr, gains ? gains->size() : 0, &c),
          "fj_controller_create");
    return ControllerPtr(c);
}

inline PlantPtr make_plant(const Model& m) {
    FjPlant* p = nullptr;
    check(fj_plant_create(m.get(), &p), "fj_plant_create");
    return PlantPtr(p);
}

}  // namespace fj
