/* Compiled as strict C11 against include/fj.h and linked with libfjc.a by
 * tests/header.rs: every declaration of the header exists in the library
 * with a compatible signature, and every compiled-in model works from C.
 * For each model: constants, a controller from the default gains, reset
 * from the scenario start, 100 steps at the dt the model allows, the
 * errors of bad input with the state unchanged, a plant step, and a drive
 * (delay and friction) given to both and a few delayed steps. */
#include "fj.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

#define CHECK(cond)                                                        \
    do {                                                                   \
        if (!(cond)) {                                                     \
            printf("abi_check: FAILED %s (line %d; last error: %s)\n",     \
                   #cond, __LINE__, fj_last_error());                      \
            failures++;                                                    \
        }                                                                  \
    } while (0)

static void check_model(const FjModel *m) {
    size_t n = fj_model_joints(m);
    const char *name = fj_model_name(m);
    CHECK(n > 0);
    CHECK(name != NULL && strlen(name) > 0);

    const FjModel *again = NULL;
    CHECK(fj_model_find(name, &again) == FJ_STATUS_OK && again == m);

    double *k = calloc(n, sizeof *k);
    double *gains = calloc(FJ_GAIN_COUNT * n, sizeof *gains);
    double *ref = calloc(FJ_REFERENCE_DERIVATIVES * n, sizeof *ref);
    double *q1 = calloc(n, sizeof *q1), *dq1 = calloc(n, sizeof *dq1);
    double *x1 = calloc(n, sizeof *x1), *x2 = calloc(n, sizeof *x2);
    double *u = calloc(n, sizeof *u);
    double *p1 = calloc(n, sizeof *p1), *p2 = calloc(n, sizeof *p2);
    double *p1b = calloc(n, sizeof *p1b), *p2b = calloc(n, sizeof *p2b);

    CHECK(fj_model_constant(m, FJ_CONST_STIFFNESS, k, n) == FJ_STATUS_OK);
    CHECK(k[0] > 0.0);
    CHECK(fj_model_constant(m, FJ_CONST_STIFFNESS, k, n + 1) == FJ_STATUS_LENGTH);
    CHECK(fj_model_constant(m, 999, k, n) == FJ_STATUS_BAD_ARGUMENT);
    CHECK(fj_model_constant(m, FJ_CONST_DEFAULT_GAINS, gains, FJ_GAIN_COUNT * n) == FJ_STATUS_OK);
    FjStatus limits = fj_model_constant(m, FJ_CONST_TORQUE_LIMITS, k, n);
    CHECK(limits == FJ_STATUS_OK || limits == FJ_STATUS_NOT_AVAILABLE);

    FjController *c = NULL;
    CHECK(fj_controller_create(m, gains, FJ_GAIN_COUNT * n, &c) == FJ_STATUS_OK && c != NULL);
    CHECK(fj_controller_model(c) == m);
    double max_dt = 0.0;
    CHECK(fj_controller_max_dt(c, &max_dt) == FJ_STATUS_OK && max_dt > 0.0);
    /* 10 kHz (or faster if the observers need it): this checks the ABI,
     * not the loop's stability, for any model a user adds. */
    double dt = max_dt < 1e-4 ? max_dt / 2.0 : 1e-4;

    CHECK(fj_model_constant(m, FJ_CONST_INITIAL_Q1, q1, n) == FJ_STATUS_OK);
    CHECK(fj_model_constant(m, FJ_CONST_INITIAL_X1, x1, n) == FJ_STATUS_OK);
    CHECK(fj_model_reference(m, 0.0, ref, FJ_REFERENCE_DERIVATIVES * n) == FJ_STATUS_OK);
    CHECK(fj_controller_step(c, dt, q1, x1, ref, u, n) == FJ_STATUS_NOT_RESET);
    CHECK(fj_controller_reset(c, q1, x1, ref, n) == FJ_STATUS_OK);

    FjPlant *plant = NULL;
    CHECK(fj_plant_create(m, &plant) == FJ_STATUS_OK && plant != NULL);
    for (int i = 0; i < 100; i++) {
        CHECK(fj_plant_state(plant, q1, NULL, x1, NULL, n) == FJ_STATUS_OK);
        CHECK(fj_model_reference(m, i * dt, ref, FJ_REFERENCE_DERIVATIVES * n) == FJ_STATUS_OK);
        CHECK(fj_controller_step(c, dt, q1, x1, ref, u, n) == FJ_STATUS_OK);
        CHECK(fj_plant_step(plant, dt, 10, u, n) == FJ_STATUS_OK);
    }
    for (size_t i = 0; i < n; i++) {
        CHECK(isfinite(u[i]));
    }

    /* Bad input: an error code, and the observers as they were. */
    CHECK(fj_controller_observers(c, p1, p2, n) == FJ_STATUS_OK);
    double keep = q1[0];
    q1[0] = NAN;
    CHECK(fj_controller_step(c, dt, q1, x1, ref, u, n) == FJ_STATUS_NON_FINITE_MEASUREMENT);
    q1[0] = keep;
    CHECK(fj_controller_step(c, -dt, q1, x1, ref, u, n) == FJ_STATUS_BAD_TIME_STEP);
    CHECK(fj_controller_step(c, NAN, q1, x1, ref, u, n) == FJ_STATUS_BAD_TIME_STEP);
    CHECK(fj_controller_step(c, 0.0, q1, x1, ref, u, n) == FJ_STATUS_BAD_TIME_STEP);
    CHECK(fj_controller_step(c, 10.0 * max_dt, q1, x1, ref, u, n) == FJ_STATUS_TIME_STEP_TOO_LARGE);
    CHECK(fj_controller_step(c, dt, NULL, x1, ref, u, n) == FJ_STATUS_BAD_POINTER);
    CHECK(fj_controller_step(c, dt, q1, x1, ref, NULL, n) == FJ_STATUS_BAD_POINTER);
    CHECK(fj_controller_step(c, dt, q1, x1, ref, q1, n) == FJ_STATUS_BAD_POINTER);
    CHECK(fj_controller_step(c, dt, q1, x1, ref, u, n + 1) == FJ_STATUS_LENGTH);
    CHECK(fj_controller_step(NULL, dt, q1, x1, ref, u, n) == FJ_STATUS_BAD_POINTER);
    CHECK(strlen(fj_last_error()) > 0);
    CHECK(fj_controller_observers(c, p1b, p2b, n) == FJ_STATUS_OK);
    CHECK(memcmp(p1, p1b, n * sizeof *p1) == 0 && memcmp(p2, p2b, n * sizeof *p2) == 0);

    gains[FJ_GAIN_KD * n] = -1.0;
    CHECK(fj_controller_set_gains(c, gains, FJ_GAIN_COUNT * n) == FJ_STATUS_BAD_GAIN);
    gains[FJ_GAIN_KD * n] = NAN;
    FjController *bad = NULL;
    CHECK(fj_controller_create(m, gains, FJ_GAIN_COUNT * n, &bad) == FJ_STATUS_BAD_GAIN && bad == NULL);

    bool has = false;
    k[0] = 0.0;
    CHECK(fj_controller_set_torque_limits(c, k, n) == FJ_STATUS_BAD_TORQUE_LIMIT);
    CHECK(fj_controller_set_torque_limits(c, NULL, 0) == FJ_STATUS_OK);
    CHECK(fj_controller_torque_limits(c, k, n, &has) == FJ_STATUS_OK && !has);

    /* A drive: the controller told a one-period delay and motor friction,
     * the plant given them; bad values refused; a few delayed steps. */
    double d_delay = -1.0, d_meas = -1.0, d_fv = 0.0;
    bool predict = false, feedforward = false;
    for (size_t i = 0; i < n; i++) {
        x2[i] = 0.1;
    }
    CHECK(fj_controller_set_drive(c, 1.0, 0.0, x2, NULL, NULL, n, 1e-3) == FJ_STATUS_OK);
    CHECK(fj_controller_drive(c, &d_delay, &d_meas, dq1, NULL, NULL, n, &d_fv) == FJ_STATUS_OK);
    CHECK(d_delay == 1.0 && d_meas == 0.0 && d_fv == 1e-3 && dq1[0] == 0.1);
    CHECK(fj_controller_set_drive(c, NAN, 0.0, NULL, NULL, NULL, n, 1e-3) == FJ_STATUS_BAD_DRIVE);
    CHECK(fj_controller_set_drive(c, FJ_MAX_DELAY + 1.0, 0.0, NULL, NULL, NULL, n, 1e-3) ==
          FJ_STATUS_BAD_DRIVE);
    CHECK(strcmp(fj_status_message(FJ_STATUS_BAD_DRIVE), "unknown status") != 0);
    CHECK(fj_controller_set_compensation(c, true, true) == FJ_STATUS_OK);
    CHECK(fj_controller_compensation(c, &predict, &feedforward) == FJ_STATUS_OK && predict &&
          feedforward);
    CHECK(fj_plant_set_drive(plant, 1.0, x2, NULL, NULL, n, 1e-3) == FJ_STATUS_OK);
    CHECK(fj_plant_set_drive(plant, -1.0, NULL, NULL, NULL, n, 1e-3) == FJ_STATUS_BAD_DRIVE);
    for (int i = 0; i < 10; i++) {
        CHECK(fj_plant_state(plant, q1, NULL, x1, NULL, n) == FJ_STATUS_OK);
        CHECK(fj_model_reference(m, (100 + i) * dt, ref, FJ_REFERENCE_DERIVATIVES * n) ==
              FJ_STATUS_OK);
        CHECK(fj_controller_step(c, dt, q1, x1, ref, u, n) == FJ_STATUS_OK);
        CHECK(fj_plant_step(plant, dt, 10, u, n) == FJ_STATUS_OK);
    }

    fj_plant_destroy(plant);
    fj_controller_destroy(c);
    free(k); free(gains); free(ref); free(q1); free(dq1); free(x1); free(x2);
    free(u); free(p1); free(p2); free(p1b); free(p2b);
    printf("abi_check: model %s (%zu joints) checked\n", name, n);
}

int main(void) {
    size_t count = fj_model_count();
    CHECK(count > 0);
    CHECK(fj_model_at(count) == NULL);
    const FjModel *none = NULL;
    CHECK(fj_model_find("no_such_arm", &none) == FJ_STATUS_UNKNOWN_MODEL && none == NULL);
    CHECK(strlen(fj_last_error()) > 0);
    CHECK(fj_model_find(NULL, &none) == FJ_STATUS_BAD_POINTER);
    CHECK(fj_model_joints((const FjModel *)&count) == 0);
    CHECK(strcmp(fj_status_message(FJ_STATUS_OK), "ok") == 0);
    /* The library is the version its header says. */
    CHECK(fj_version_major() == FJ_VERSION_MAJOR && fj_version_minor() == FJ_VERSION_MINOR &&
          fj_version_patch() == FJ_VERSION_PATCH);
    {
        char numbers[64];
        snprintf(numbers, sizeof numbers, "%u.%u.%u", (unsigned)FJ_VERSION_MAJOR,
                 (unsigned)FJ_VERSION_MINOR, (unsigned)FJ_VERSION_PATCH);
        CHECK(fj_version() != NULL && strncmp(fj_version(), numbers, strlen(numbers)) == 0);
    }
    for (size_t i = 0; i < count; i++) {
        check_model(fj_model_at(i));
    }
    if (failures == 0) {
        printf("abi_check: ok (%zu models)\n", count);
        return 0;
    }
    return 1;
}
