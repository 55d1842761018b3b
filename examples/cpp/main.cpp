// Closes the loop of FjEffortController against the model's own
// flexible-joint plant (fj_plant_*, eqs 1–2 by RK4) along the model's
// scenario: the plant starts at the scenario's initial state, the
// controller tracks the scenario's reference. Prints the tracking error
// and exits 1 when the second half's max |e1| exceeds --max-e1.
//
//   fj_example --model two_link --rate 1000 [--duration S] [--max-e1 RAD]
//              [--plant-dt S]
//
// |e1| is the Euclidean norm over the joints of e1 = q1 − q1d at one
// control sample, as in `fj simulate`'s summary (which takes it every
// 0.01 s; here at every update).
#include "fj_effort_controller.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

struct Options {
    std::string model = "two_link";
    double rate = 1000.0;      // control rate, Hz
    double duration = -1.0;    // s; < 0: the scenario's
    double max_e1 = -1.0;      // rad; < 0: report only
    double plant_dt = 1e-4;    // longest RK4 step of the plant, s
};

[[noreturn]] void usage(const char* why) {
    std::fprintf(stderr,
                 "error: %s\nusage: fj_example --model NAME --rate HZ [--duration S] [--max-e1 RAD] "
                 "[--plant-dt S]\n",
                 why);
    std::exit(2);
}

double number(const char* flag, const char* text) {
    char* end = nullptr;
    double v = std::strtod(text, &end);
    if (end == text || *end != '\0' || !std::isfinite(v) || v <= 0.0) {
        std::string why = std::string("invalid value '") + text + "' for '" + flag + "': need a number > 0";
        usage(why.c_str());
    }
    return v;
}

Options parse(int argc, char** argv) {
    Options o;
    for (int i = 1; i < argc; i++) {
        const char* flag = argv[i];
        if (i + 1 >= argc) usage((std::string("missing value for '") + flag + "'").c_str());
        const char* value = argv[++i];
        if (!std::strcmp(flag, "--model")) o.model = value;
        else if (!std::strcmp(flag, "--rate")) o.rate = number(flag, value);
        else if (!std::strcmp(flag, "--duration")) o.duration = number(flag, value);
        else if (!std::strcmp(flag, "--max-e1")) o.max_e1 = number(flag, value);
        else if (!std::strcmp(flag, "--plant-dt")) o.plant_dt = number(flag, value);
        else usage((std::string("unknown option '") + flag + "'").c_str());
    }
    return o;
}

}  // namespace

int main(int argc, char** argv) {
    Options opt = parse(argc, argv);
    using example::CallbackReturn;

    // The "hardware": the plant and the doubles its interfaces expose.
    fj::Model model;
    fj::PlantPtr plant;
    try {
        model = fj::Model(opt.model);
        plant = fj::make_plant(model);
    } catch (const fj::Error& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
    const std::size_t n = model.joints();
    std::vector<double> position(n), motor_position(n), effort(n, 0.0);
    auto read_hardware = [&] {
        return fj_plant_state(plant.get(), position.data(), nullptr, motor_position.data(), nullptr, n);
    };

    std::vector<std::string> joints;
    for (std::size_t i = 0; i < n; i++) joints.push_back("joint" + std::to_string(i + 1));
    example::FjEffortController controller;
    if (controller.on_configure(opt.model, joints) != CallbackReturn::SUCCESS) return 1;
    std::vector<example::StateInterface> state;
    for (std::size_t i = 0; i < n; i++) state.push_back({joints[i] + "/position", &position[i]});
    for (std::size_t i = 0; i < n; i++) state.push_back({joints[i] + "/motor_position", &motor_position[i]});
    std::vector<example::CommandInterface> command;
    for (std::size_t i = 0; i < n; i++) command.push_back({joints[i] + "/effort", &effort[i]});
    controller.assign_interfaces(std::move(state), std::move(command));

    const double period = 1.0 / opt.rate;
    const double duration = opt.duration > 0.0 ? opt.duration : model.scenario_duration();
    const long updates = std::lround(duration * opt.rate);
    const unsigned substeps = static_cast<unsigned>(std::ceil(period / opt.plant_dt - 1e-9));

    if (read_hardware() != FJ_STATUS_OK) return 1;
    if (controller.on_activate(0.0) != CallbackReturn::SUCCESS) return 1;

    double max_e1 = 0.0, max_e1_second_half = 0.0, max_u = 0.0;
    for (long k = 0; k <= updates; k++) {
        const double t = k * period;
        // The controller manager's cycle: read, update, write.
        if (read_hardware() != FJ_STATUS_OK) {
            std::fprintf(stderr, "error: plant: %s\n", fj_last_error());
            return 1;
        }
        if (controller.update(t, period) != example::ReturnType::OK) {
            std::fprintf(stderr, "error: update at t = %.4f s: %s\n", t, fj_last_error());
            return 1;
        }
        double e1 = 0.0, u = 0.0;
        for (std::size_t i = 0; i < n; i++) {
            const double e = position[i] - controller.q1d(i);
            e1 += e * e;
            u += effort[i] * effort[i];
        }
        e1 = std::sqrt(e1);
        max_e1 = std::fmax(max_e1, e1);
        max_u = std::fmax(max_u, std::sqrt(u));
        if (t >= duration / 2.0) max_e1_second_half = std::fmax(max_e1_second_half, e1);
        if (k == updates) break;
        if (fj_plant_step(plant.get(), period, substeps, effort.data(), n) != FJ_STATUS_OK) {
            std::fprintf(stderr, "error: plant at t = %.4f s: %s\n", t, fj_last_error());
            return 1;
        }
    }

    std::printf("model %s (%zu joints), %.0f Hz, %ld updates over %.3f s, plant RK4 %u substeps\n",
                model.name().c_str(), n, opt.rate, updates, duration, substeps);
    std::printf("max |e1|               %.4e rad\n", max_e1);
    std::printf("max |e1|, second half  %.4e rad\n", max_e1_second_half);
    std::printf("max |u|                %.4e N*m\n", max_u);
    if (opt.max_e1 > 0.0) {
        const bool ok = max_e1_second_half <= opt.max_e1;
        std::printf("%s: second-half max |e1| %s %.1e rad\n", ok ? "converged" : "FAILED", ok ? "<=" : ">",
                    opt.max_e1);
        return ok ? 0 : 1;
    }
    return 0;
}
