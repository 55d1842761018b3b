// Closes the loop of FjEffortController against the model's own
// flexible-joint plant (fj_plant_*, eqs 1–2 by RK4) along the model's
// scenario: the plant starts at the scenario's initial state, the
// controller tracks the scenario's reference. Prints the tracking error
// and exits 1 when the second half's max |e1| exceeds --max-e1.
//
//   fj_example --model two_link --rate 1000 [--duration S] [--max-e1 RAD]
//              [--plant-dt S] [drive options]
//
// Drive options (README.md here: mapping a drive's interfaces), each one
// value for every joint or N comma-separated values, one per joint:
//   --link-counts C   --motor-counts C   (per turn; 2^20 is accepted)
//   --gear-ratio N    --link-sign ±1     --motor-sign ±1
//   --link-offset C   --motor-offset C   --torque-constant NM_PER_UNIT
// With them the simulated hardware takes the drive's command (motor current
// or torque) and reports its encoders in counts, rounded to whole counts
// where --link-counts or --motor-counts gives the counts per turn; the
// controller converts both ways with the same parameters. Without them the
// interfaces carry q1, x1 in rad and u in N·m, unquantised.
//
// |e1| is the Euclidean norm over the joints of e1 = q1 − q1d at one
// control sample (q1 the plant's, not the encoder's), as in `fj simulate`'s
// summary (which takes it every 0.01 s; here at every update).
#include "fj_effort_controller.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

namespace {

struct Options {
    std::string model = "two_link";
    double rate = 1000.0;      // control rate, Hz
    double duration = -1.0;    // s; < 0: the scenario's
    double max_e1 = -1.0;      // rad; < 0: report only
    double plant_dt = 1e-4;    // longest RK4 step of the plant, s
    // Drive options as given (flag, text), expanded per joint once the
    // model's N is known.
    std::vector<std::pair<std::string, std::string>> drive;
};

[[noreturn]] void usage(const char* why) {
    std::fprintf(stderr,
                 "error: %s\nusage: fj_example --model NAME --rate HZ [--duration S] [--max-e1 RAD] "
                 "[--plant-dt S]\n"
                 "       [--link-counts C] [--motor-counts C] [--gear-ratio N] [--link-sign S] [--motor-sign S]\n"
                 "       [--link-offset C] [--motor-offset C] [--torque-constant K]  (each: one value or N, "
                 "comma-separated)\n",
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

bool is_drive_flag(const char* flag) {
    for (const char* f : {"--link-counts", "--motor-counts", "--gear-ratio", "--link-sign", "--motor-sign",
                          "--link-offset", "--motor-offset", "--torque-constant"}) {
        if (!std::strcmp(flag, f)) return true;
    }
    return false;
}

// A finite number, or B^E (2^20) for counts.
bool any_number(const std::string& text, double& v) {
    const char* s = text.c_str();
    char* end = nullptr;
    v = std::strtod(s, &end);
    if (end != s && *end == '^') {
        const char* e = end + 1;
        double exponent = std::strtod(e, &end);
        if (end == e) return false;
        v = std::pow(v, exponent);
    }
    return end != s && *end == '\0' && std::isfinite(v);
}

// The joints' drives from the drive options: each a list of 1 or n values.
std::vector<example::JointDrive> drives(const Options& o, std::size_t n) {
    if (o.drive.empty()) return {};
    std::vector<example::JointDrive> d(n);
    for (const auto& [flag, text] : o.drive) {
        std::vector<double> values;
        std::size_t start = 0;
        while (true) {
            std::size_t comma = text.find(',', start);
            std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
            double v = 0.0;
            if (!any_number(item, v)) {
                usage(("invalid value '" + item + "' in '" + flag + " " + text + "': need a number").c_str());
            }
            values.push_back(v);
            if (comma == std::string::npos) break;
            start = comma + 1;
        }
        if (values.size() != 1 && values.size() != n) {
            usage(("'" + flag + " " + text + "': give 1 value or " + std::to_string(n) + " (one per joint), not " +
                   std::to_string(values.size()))
                      .c_str());
        }
        for (std::size_t i = 0; i < n; i++) {
            double v = values[values.size() == 1 ? 0 : i];
            example::JointDrive& j = d[i];
            if (flag == "--link-counts") j.link_counts_per_rev = v;
            else if (flag == "--motor-counts") j.motor_counts_per_rev = v;
            else if (flag == "--gear-ratio") j.gear_ratio = v;
            else if (flag == "--link-sign") j.link_sign = v;
            else if (flag == "--motor-sign") j.motor_sign = v;
            else if (flag == "--link-offset") j.link_offset = v;
            else if (flag == "--motor-offset") j.motor_offset = v;
            else j.torque_constant = v;
        }
    }
    for (std::size_t i = 0; i < n; i++) {
        std::string why = d[i].check();
        if (!why.empty()) usage(("drive of joint " + std::to_string(i + 1) + ": " + why).c_str());
    }
    return d;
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
        else if (is_drive_flag(flag)) o.drive.emplace_back(flag, value);
        else usage((std::string("unknown option '") + flag + "'").c_str());
    }
    return o;
}

}  // namespace

int main(int argc, char** argv) {
    Options opt = parse(argc, argv);
    // The library loaded is the one fj.h describes (0.x: the same minor).
    if (fj_version_major() != FJ_VERSION_MAJOR || fj_version_minor() != FJ_VERSION_MINOR) {
        std::fprintf(stderr, "error: fj.h is version %u.%u, the library loaded is %s\n", (unsigned)FJ_VERSION_MAJOR,
                     (unsigned)FJ_VERSION_MINOR, fj_version());
        return 1;
    }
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
    // The drives: the hardware reports encoder counts and takes commands
    // in their units; the controller is given the same parameters.
    const std::vector<example::JointDrive> drive = drives(opt, n);
    const bool counts = !drive.empty();
    // Whole counts only for an encoder whose counts per turn were given
    // (else its "counts" are radians, the default).
    bool given_link_counts = false, given_motor_counts = false;
    for (const auto& option : opt.drive) {
        given_link_counts = given_link_counts || option.first == "--link-counts";
        given_motor_counts = given_motor_counts || option.first == "--motor-counts";
    }
    const std::vector<example::JointDrive> hardware = counts ? drive : std::vector<example::JointDrive>(n);
    std::vector<double> q1(n), x1(n), u(n, 0.0);
    std::vector<double> position(n), motor_position(n), effort(n, 0.0);
    auto read_hardware = [&] {
        FjStatus s = fj_plant_state(plant.get(), q1.data(), nullptr, x1.data(), nullptr, n);
        for (std::size_t i = 0; i < n; i++) {
            position[i] = hardware[i].link_counts(q1[i]);
            motor_position[i] = hardware[i].motor_counts(x1[i]);
            if (given_link_counts) position[i] = std::round(position[i]);
            if (given_motor_counts) motor_position[i] = std::round(motor_position[i]);
        }
        return s;
    };

    std::vector<std::string> joints;
    for (std::size_t i = 0; i < n; i++) joints.push_back("joint" + std::to_string(i + 1));
    example::FjEffortController controller;
    if (controller.on_configure(opt.model, joints, drive) != CallbackReturn::SUCCESS) return 1;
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
        // The drives turn the commands into link-side torque.
        double e1 = 0.0, u_norm = 0.0;
        for (std::size_t i = 0; i < n; i++) {
            u[i] = hardware[i].u(effort[i]);
            const double e = q1[i] - controller.q1d(i);
            e1 += e * e;
            u_norm += u[i] * u[i];
        }
        e1 = std::sqrt(e1);
        max_e1 = std::fmax(max_e1, e1);
        max_u = std::fmax(max_u, std::sqrt(u_norm));
        if (t >= duration / 2.0) max_e1_second_half = std::fmax(max_e1_second_half, e1);
        if (k == updates) break;
        if (fj_plant_step(plant.get(), period, substeps, u.data(), n) != FJ_STATUS_OK) {
            std::fprintf(stderr, "error: plant at t = %.4f s: %s\n", t, fj_last_error());
            return 1;
        }
    }

    std::printf("fj %s; model %s (%zu joints), %.0f Hz, %ld updates over %.3f s, plant RK4 %u substeps%s\n",
                fj_version(), model.name().c_str(), n, opt.rate, updates, duration, substeps,
                counts ? ", encoder counts and drive commands" : "");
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
