/* Compiled as strict C11 against include/fj.h and linked with libfjc.a by
 * tests/header.rs: the reference filter handle from C.
 * - A step set-point, sampled at 1 kHz: the start held before it, the
 *   velocity, acceleration and jerk within their limits on every sample,
 *   each sample within a velocity limit's step of the last, and the end at
 *   the target at rest (all four derivatives exactly zero).
 * - A set-point that arrives while the reference moves: the five values
 *   just before it and just after it agree.
 * - Each bad input (time backwards, NaN target, zero limit, bad durations,
 *   NULL, wrong lengths) gives its status and a message, and changes
 *   nothing: the output, the handle, and every later sample.
 * - two_link's controller and plant at 1 kHz track the filtered reference
 *   of a set-point stream at 100 Hz. */
#include "fj.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

#define CHECK(cond)                                                              \
    do {                                                                         \
        if (!(cond)) {                                                           \
            printf("reference_filter_check: FAILED %s (line %d; last error: %s)\n", \
                   #cond, __LINE__, fj_last_error());                            \
            failures++;                                                          \
        }                                                                        \
    } while (0)

enum { N = 2 };

static const double START[N] = {0.1, -0.2};
static const double VEL[N] = {1.0, 0.5};
static const double ACC[N] = {5.0, 4.0};
static const double JERK[N] = {50.0, 40.0};

static int contains(const char *text, const char *word) {
    return strstr(text, word) != NULL;
}

static FjReferenceFilter *make(void) {
    FjReferenceFilter *f = NULL;
    CHECK(fj_reference_filter_create(N, START, VEL, ACC, JERK,
                                     FJ_REFERENCE_FILTER_DEFAULT_MIN_DURATION,
                                     FJ_REFERENCE_FILTER_DEFAULT_MAX_DURATION,
                                     &f) == FJ_STATUS_OK);
    CHECK(f != NULL);
    return f;
}

/* A step from the start, sampled at 1 kHz until well past its arrival. */
static void step(void) {
    FjReferenceFilter *f = make();
    CHECK(fj_reference_filter_joints(f) == N);
    CHECK(fj_reference_filter_within_limits(f));
    CHECK(fj_reference_filter_peak_ratio(f) == 0.0);
    CHECK(isinf(fj_reference_filter_arrival(f)) && fj_reference_filter_arrival(f) < 0.0);
    double r[5 * N];
    CHECK(fj_reference_filter_sample(f, 0.05, r, 5 * N) == FJ_STATUS_OK);
    CHECK(r[0] == START[0] && r[1] == START[1] && r[N] == 0.0 && r[4 * N + 1] == 0.0);

    const double target[N] = {1.1, 0.3}, t0 = 0.1, dt = 1e-3;
    CHECK(fj_reference_filter_set_point(f, t0, target, N) == FJ_STATUS_OK);
    CHECK(fj_reference_filter_within_limits(f));
    double arrival = fj_reference_filter_arrival(f);
    /* Joint 0 goes 1 rad at up to 1 rad/s: at least 1 s. */
    CHECK(arrival > t0 + 1.0 && arrival < t0 + 10.0);
    double peak[3] = {0.0, 0.0, 0.0}, last[N] = {START[0], START[1]}, worst_step = 0.0;
    for (int k = 0; t0 + k * dt <= arrival + 0.5; k++) {
        CHECK(fj_reference_filter_sample(f, t0 + k * dt, r, 5 * N) == FJ_STATUS_OK);
        for (int i = 0; i < N; i++) {
            const double limit[3] = {VEL[i], ACC[i], JERK[i]};
            for (int d = 0; d < 3; d++) {
                double ratio = fabs(r[(d + 1) * N + i]) / limit[d];
                peak[d] = ratio > peak[d] ? ratio : peak[d];
            }
            double moved = fabs(r[i] - last[i]) / (VEL[i] * dt);
            worst_step = moved > worst_step ? moved : worst_step;
            last[i] = r[i];
        }
    }
    printf("reference_filter_check: step, peak velocity/acceleration/jerk ratios %.4f %.4f %.4f, "
           "filter peak ratio %.4f, arrival %.3f s\n",
           peak[0], peak[1], peak[2], fj_reference_filter_peak_ratio(f), arrival - t0);
    for (int d = 0; d < 3; d++) {
        CHECK(peak[d] <= 1.0 + 1e-9);
    }
    CHECK(peak[0] > 0.9); /* the velocity limit is what sets the duration */
    CHECK(worst_step <= 1.0 + 1e-9);
    CHECK(fj_reference_filter_sample(f, arrival, r, 5 * N) == FJ_STATUS_OK);
    for (int i = 0; i < N; i++) {
        CHECK(r[i] == target[i]);
        for (int d = 1; d < 5; d++) {
            CHECK(r[d * N + i] == 0.0);
        }
    }

    /* A new set-point while moving: the reference does not jump. */
    const double back[N] = {0.0, 0.5};
    double t1 = t0 + 0.5 * (arrival - t0), before[5 * N], after[5 * N];
    CHECK(fj_reference_filter_sample(f, t1, before, 5 * N) == FJ_STATUS_OK);
    CHECK(fj_reference_filter_set_point(f, t1, back, N) == FJ_STATUS_OK);
    CHECK(fj_reference_filter_sample(f, t1, after, 5 * N) == FJ_STATUS_OK);
    for (int i = 0; i < 5 * N; i++) {
        CHECK(fabs(after[i] - before[i]) <= 1e-9 * (1.0 + fabs(before[i])));
    }
    CHECK(fj_reference_filter_sample(f, 1e3, r, 5 * N) == FJ_STATUS_OK);
    CHECK(r[0] == back[0] && r[1] == back[1] && r[N] == 0.0);
    fj_reference_filter_destroy(f);
}

/* Samples at 0.3 .. 3.3 s into `out` (31 * 5 * N doubles). */
static void record(const FjReferenceFilter *f, double *out) {
    for (int k = 0; k <= 30; k++) {
        CHECK(fj_reference_filter_sample(f, 0.3 + 0.1 * k, out + k * 5 * N, 5 * N) == FJ_STATUS_OK);
    }
}

static void bad_input(void) {
    FjReferenceFilter *f = make();
    const double target[N] = {0.6, 0.2};
    CHECK(fj_reference_filter_set_point(f, 0.5, target, N) == FJ_STATUS_OK);
    static double before[31 * 5 * N], after[31 * 5 * N];
    record(f, before);

    CHECK(fj_reference_filter_set_point(f, 0.4, target, N) == FJ_STATUS_TIMES_NOT_INCREASING);
    CHECK(contains(fj_last_error(), "before the last set-point"));
    const double nan_target[N] = {0.6, NAN};
    CHECK(fj_reference_filter_set_point(f, 0.7, nan_target, N) == FJ_STATUS_NON_FINITE_REFERENCE);
    CHECK(contains(fj_last_error(), "target"));
    CHECK(fj_reference_filter_set_point(f, NAN, target, N) == FJ_STATUS_BAD_ARGUMENT);
    CHECK(contains(fj_last_error(), "NaN"));
    CHECK(fj_reference_filter_set_point(f, 0.7, target, N + 1) == FJ_STATUS_LENGTH);
    CHECK(fj_reference_filter_set_point(f, 0.7, NULL, N) == FJ_STATUS_BAD_POINTER);
    CHECK(contains(fj_last_error(), "target"));
    CHECK(fj_reference_filter_set_point(NULL, 0.7, target, N) == FJ_STATUS_BAD_POINTER);
    CHECK(contains(fj_last_error(), "handle"));
    record(f, after);
    CHECK(memcmp(before, after, sizeof before) == 0);

    double r[5 * N], keep[5 * N];
    CHECK(fj_reference_filter_sample(f, 0.6, r, 5 * N) == FJ_STATUS_OK);
    memcpy(keep, r, sizeof r);
    CHECK(fj_reference_filter_sample(f, NAN, r, 5 * N) == FJ_STATUS_BAD_ARGUMENT);
    CHECK(fj_reference_filter_sample(f, 0.6, r, 5 * N - 1) == FJ_STATUS_LENGTH);
    CHECK(contains(fj_last_error(), "5*N"));
    CHECK(fj_reference_filter_sample(f, 0.6, NULL, 5 * N) == FJ_STATUS_BAD_POINTER);
    CHECK(fj_reference_filter_sample(NULL, 0.6, r, 5 * N) == FJ_STATUS_BAD_POINTER);
    CHECK(memcmp(keep, r, sizeof r) == 0);
    CHECK(fj_reference_filter_joints(NULL) == 0 && !fj_reference_filter_within_limits(NULL));
    CHECK(isnan(fj_reference_filter_peak_ratio(NULL)) && isnan(fj_reference_filter_arrival(NULL)));
    fj_reference_filter_destroy(f);
    fj_reference_filter_destroy(NULL);

    /* Set-up: a zero limit, a NaN start, bad durations, NULL; *out as it was. */
    FjReferenceFilter *g = NULL;
    const double zero_vel[N] = {1.0, 0.0}, nan_start[N] = {0.0, NAN};
    CHECK(fj_reference_filter_create(N, START, zero_vel, ACC, JERK, 0.05, 60.0, &g) ==
          FJ_STATUS_BAD_ARGUMENT);
    CHECK(contains(fj_last_error(), "joint 1") && contains(fj_last_error(), "velocity"));
    CHECK(fj_reference_filter_create(N, nan_start, VEL, ACC, JERK, 0.05, 60.0, &g) ==
          FJ_STATUS_NON_FINITE_REFERENCE);
    CHECK(contains(fj_last_error(), "joint 1") && contains(fj_last_error(), "start"));
    CHECK(fj_reference_filter_create(N, START, VEL, ACC, JERK, 0.0, 60.0, &g) ==
          FJ_STATUS_BAD_ARGUMENT);
    CHECK(contains(fj_last_error(), "min_duration"));
    CHECK(fj_reference_filter_create(N, START, VEL, ACC, JERK, 1.0, 0.5, &g) ==
          FJ_STATUS_BAD_ARGUMENT);
    CHECK(fj_reference_filter_create(0, START, VEL, ACC, JERK, 0.05, 60.0, &g) ==
          FJ_STATUS_BAD_ARGUMENT);
    CHECK(fj_reference_filter_create(N, NULL, VEL, ACC, JERK, 0.05, 60.0, &g) ==
          FJ_STATUS_BAD_POINTER);
    CHECK(contains(fj_last_error(), "start"));
    CHECK(fj_reference_filter_create(N, START, VEL, NULL, JERK, 0.05, 60.0, &g) ==
          FJ_STATUS_BAD_POINTER);
    CHECK(contains(fj_last_error(), "acceleration_limits"));
    CHECK(fj_reference_filter_create(N, START, VEL, ACC, JERK, 0.05, 60.0, NULL) ==
          FJ_STATUS_BAD_POINTER);
    CHECK(g == NULL);
}

/* two_link at 1 kHz on its plant, tracking the filtered reference of
 * set-points at 100 Hz: a 0.5 Hz sine of 0.3 rad around the start, held
 * between set-points (a staircase), then a hold. */
static void two_link_tracks(void) {
    const FjModel *m = NULL;
    CHECK(fj_model_find("two_link", &m) == FJ_STATUS_OK);
    double q1[2], x1[2];
    CHECK(fj_model_constant(m, FJ_CONST_INITIAL_Q1, q1, 2) == FJ_STATUS_OK);
    const double vel[2] = {2.0, 2.0}, acc[2] = {20.0, 20.0}, jerk[2] = {200.0, 200.0};
    const double start[2] = {q1[0], q1[1]};
    FjReferenceFilter *f = NULL;
    CHECK(fj_reference_filter_create(2, start, vel, acc, jerk, 0.05, 60.0, &f) == FJ_STATUS_OK);
    FjController *c = NULL;
    FjPlant *p = NULL;
    CHECK(fj_controller_create(m, NULL, 0, &c) == FJ_STATUS_OK);
    CHECK(fj_plant_create(m, &p) == FJ_STATUS_OK);
    double r[10], u[2], worst = 0.0;
    const double dt = 1e-3;
    int all_within = 1;
    for (int k = 0; k <= 5000; k++) {
        double t = k * dt;
        if (k % 10 == 0 && k <= 4000) {
            double s = 0.3 * sin(3.14159265358979323846 * t);
            const double target[2] = {start[0] + s, start[1] - s};
            CHECK(fj_reference_filter_set_point(f, t, target, 2) == FJ_STATUS_OK);
            all_within &= fj_reference_filter_within_limits(f);
        }
        CHECK(fj_plant_state(p, q1, NULL, x1, NULL, 2) == FJ_STATUS_OK);
        CHECK(fj_reference_filter_sample(f, t, r, 10) == FJ_STATUS_OK);
        if (k == 0) {
            CHECK(fj_controller_reset(c, q1, x1, r, 2) == FJ_STATUS_OK);
        }
        if (k >= 1000) { /* after the observers' start */
            double e = hypot(q1[0] - r[0], q1[1] - r[1]);
            worst = e > worst ? e : worst;
        }
        CHECK(fj_controller_step(c, dt, q1, x1, r, u, 2) == FJ_STATUS_OK);
        CHECK(fj_plant_step(p, dt, 10, u, 2) == FJ_STATUS_OK);
    }
    printf("reference_filter_check: two_link, set-points at 100 Hz, max |e1| from 1 s = %.3e rad, "
           "every plan within the limits: %s\n",
           worst, all_within ? "yes" : "no");
    CHECK(all_within);
    CHECK(worst < 5e-3); /* measured 2.41e-3 rad: the 0.3 rad sine re-planned every 10 ms */
    fj_plant_destroy(p);
    fj_controller_destroy(c);
    fj_reference_filter_destroy(f);
}

int main(void) {
    step();
    bad_input();
    two_link_tracks();
    if (failures == 0) {
        printf("reference_filter_check: ok\n");
        return 0;
    }
    return 1;
}
