/* Compiled as strict C11 against include/fj.h and linked with libfjc.a by
 * tests/header.rs: the trajectory handle from C, its samples checked
 * against values computed here another way.
 * - Two waypoints, positions only: the degree-9 rest-to-rest polynomial
 *   q0 + (q1 - q0) s(tau), s = tau^5 (126 - 420 tau + 540 tau^2
 *   - 315 tau^3 + 70 tau^4), and its derivatives.
 * - A quadratic motion given with its velocities and accelerations is
 *   reproduced exactly between the knots (jerk and snap zero).
 * - Positions only: the waypoint at each knot, zero velocity and
 *   acceleration at the ends, the parabola's at an inner knot.
 * - Each bad input gives its status and a message, and writes nothing.
 * - two_link's controller and plant track a trajectory sampled into the
 *   controller's reference layout. */
#include "fj.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

#define CHECK(cond)                                                        \
    do {                                                                   \
        if (!(cond)) {                                                     \
            printf("trajectory_check: FAILED %s (line %d; last error: %s)\n", \
                   #cond, __LINE__, fj_last_error());                      \
            failures++;                                                    \
        }                                                                  \
    } while (0)

/* |a - b| within `tol` relative to 1 + |b|. */
static int near(double a, double b, double tol) {
    return fabs(a - b) <= tol * (1.0 + fabs(b));
}

static int contains(const char *text, const char *word) {
    return strstr(text, word) != NULL;
}

/* Two waypoints of two joints, rest to rest over h = 1.5 s. */
static void rest_to_rest(void) {
    const double t[2] = {0.5, 2.0}, q[4] = {0.0, 1.0, 2.0, -1.0};
    const double h = 1.5;
    FjTrajectory *w = NULL;
    CHECK(fj_trajectory_create(2, 2, t, q, NULL, NULL, &w) == FJ_STATUS_OK && w != NULL);
    CHECK(fj_trajectory_joints(w) == 2);
    CHECK(fj_trajectory_start(w) == 0.5 && fj_trajectory_end(w) == 2.0);
    double r[10];
    for (int step = 0; step <= 10; step++) {
        double tau = step / 10.0, x = tau;
        double s = pow(x, 5) * (126 - 420 * x + 540 * x * x - 315 * pow(x, 3) + 70 * pow(x, 4));
        double ds = 630 * pow(x, 4) * pow(1 - x, 4); /* s' = 630 tau^4 (1 - tau)^4 */
        double d2s = 2520 * pow(x, 3) * pow(1 - x, 3) * (1 - 2 * x);
        CHECK(fj_trajectory_sample(w, t[0] + tau * h, r, 10) == FJ_STATUS_OK);
        for (int i = 0; i < 2; i++) {
            double dq = q[2 + i] - q[i];
            CHECK(near(r[i], q[i] + dq * s, 1e-12));
            CHECK(near(r[2 + i], dq * ds / h, 1e-11));
            CHECK(near(r[4 + i], dq * d2s / (h * h), 1e-10));
        }
    }
    /* Halfway is halfway (the polynomial is odd about tau = 1/2). */
    CHECK(fj_trajectory_sample(w, t[0] + 0.5 * h, r, 10) == FJ_STATUS_OK);
    CHECK(near(r[0], 1.0, 1e-14) && near(r[1], 0.0, 1e-14));
    /* Before and after: the ends held at rest. */
    CHECK(fj_trajectory_sample(w, -3.0, r, 10) == FJ_STATUS_OK);
    CHECK(r[0] == 0.0 && r[1] == 1.0 && r[2] == 0.0 && r[9] == 0.0);
    CHECK(fj_trajectory_sample(w, 9.0, r, 10) == FJ_STATUS_OK);
    CHECK(r[0] == 2.0 && r[1] == -1.0 && r[3] == 0.0 && r[8] == 0.0);
    fj_trajectory_destroy(w);
}

/* q(t) = 0.3 - 0.4 t + 0.7 t^2 (joint 0) and its negative (joint 1) at
 * irregular knots, with the velocities and accelerations given. */
static void quadratic(void) {
    enum { K = 5 };
    const double t[K] = {0.0, 0.4, 1.1, 1.5, 2.6};
    double q[2 * K], v[2 * K], a[2 * K];
    for (int k = 0; k < K; k++) {
        double x = t[k];
        q[2 * k] = 0.3 - 0.4 * x + 0.7 * x * x, q[2 * k + 1] = -q[2 * k];
        v[2 * k] = -0.4 + 1.4 * x, v[2 * k + 1] = -v[2 * k];
        a[2 * k] = 1.4, a[2 * k + 1] = -1.4;
    }
    FjTrajectory *w = NULL;
    CHECK(fj_trajectory_create(2, K, t, q, v, a, &w) == FJ_STATUS_OK);
    double r[10];
    for (double x = 0.0; x < 2.6; x += 0.037) {
        CHECK(fj_trajectory_sample(w, x, r, 10) == FJ_STATUS_OK);
        double want[5] = {0.3 - 0.4 * x + 0.7 * x * x, -0.4 + 1.4 * x, 1.4, 0.0, 0.0};
        for (int d = 0; d < 5; d++) {
            CHECK(near(r[2 * d], want[d], 1e-10));
            CHECK(near(r[2 * d + 1], -want[d], 1e-10));
        }
    }
    fj_trajectory_destroy(w);
}

/* Positions only, three joints: knots, ends, an inner knot's parabola. */
static void positions_only(void) {
    enum { K = 4, N = 3 };
    const double t[K] = {0.0, 0.5, 1.2, 2.0};
    const double q[K * N] = {0.1, -0.2, 0.3, 0.4, 0.0, -0.1, 0.2, 0.5, 0.6, -0.3, 0.1, 0.0};
    FjTrajectory *w = NULL;
    CHECK(fj_trajectory_create(N, K, t, q, NULL, NULL, &w) == FJ_STATUS_OK);
    double r[5 * N];
    for (int k = 0; k < K; k++) {
        CHECK(fj_trajectory_sample(w, t[k], r, 5 * N) == FJ_STATUS_OK);
        for (int i = 0; i < N; i++) {
            CHECK(r[i] == q[k * N + i]);
            CHECK(r[3 * N + i] == 0.0 && r[4 * N + i] == 0.0); /* jerk, snap */
            if (k == 0 || k == K - 1) {
                CHECK(r[N + i] == 0.0 && r[2 * N + i] == 0.0);
            }
        }
    }
    /* Knot 1: v = (h1 m0 + h0 m1) / (h0 + h1), a = 2 (m1 - m0) / (h0 + h1). */
    CHECK(fj_trajectory_sample(w, t[1], r, 5 * N) == FJ_STATUS_OK);
    double h0 = t[1] - t[0], h1 = t[2] - t[1];
    for (int i = 0; i < N; i++) {
        double m0 = (q[N + i] - q[i]) / h0, m1 = (q[2 * N + i] - q[N + i]) / h1;
        CHECK(near(r[N + i], (h1 * m0 + h0 * m1) / (h0 + h1), 1e-12));
        CHECK(near(r[2 * N + i], 2.0 * (m1 - m0) / (h0 + h1), 1e-12));
    }
    /* Continuous to the fourth derivative across knot 2: each jump shrinks
     * with the width looked at (a tenth of it, a tenth of the jump and
     * rounding); a real jump would not. */
    double wide[2][5 * N], narrow[2][5 * N];
    CHECK(fj_trajectory_sample(w, t[2] - 1e-6, wide[0], 5 * N) == FJ_STATUS_OK);
    CHECK(fj_trajectory_sample(w, t[2] + 1e-6, wide[1], 5 * N) == FJ_STATUS_OK);
    CHECK(fj_trajectory_sample(w, t[2] - 1e-7, narrow[0], 5 * N) == FJ_STATUS_OK);
    CHECK(fj_trajectory_sample(w, t[2] + 1e-7, narrow[1], 5 * N) == FJ_STATUS_OK);
    for (int i = 0; i < 5 * N; i++) {
        double jump_wide = fabs(wide[1][i] - wide[0][i]);
        double jump_narrow = fabs(narrow[1][i] - narrow[0][i]);
        CHECK(jump_narrow <= 0.2 * jump_wide + 1e-9 * (1.0 + fabs(narrow[0][i])));
    }

    /* Bad samples: a status, a message, and the output as it was. */
    double keep[5 * N];
    memcpy(keep, r, sizeof r);
    CHECK(fj_trajectory_sample(w, NAN, r, 5 * N) == FJ_STATUS_BAD_ARGUMENT);
    CHECK(contains(fj_last_error(), "NaN"));
    CHECK(fj_trajectory_sample(w, 0.3, r, 5 * N - 1) == FJ_STATUS_LENGTH);
    CHECK(fj_trajectory_sample(w, 0.3, NULL, 5 * N) == FJ_STATUS_BAD_POINTER);
    CHECK(fj_trajectory_sample(NULL, 0.3, r, 5 * N) == FJ_STATUS_BAD_POINTER);
    CHECK(memcmp(keep, r, sizeof r) == 0);
    CHECK(fj_trajectory_joints(NULL) == 0 && isnan(fj_trajectory_start(NULL)));
    fj_trajectory_destroy(w);
    fj_trajectory_destroy(NULL);
}

/* Each bad input: its status, a message naming where, *out unchanged. */
static void bad_input(void) {
    double t[4] = {0.0, 0.5, 1.2, 2.0};
    double q[8] = {0.1, -0.2, 0.4, 0.0, 0.2, 0.5, 0.6, -0.3};
    FjTrajectory *w = NULL;

    t[2] = 0.4; /* unsorted */
    CHECK(fj_trajectory_create(2, 4, t, q, NULL, NULL, &w) == FJ_STATUS_TIMES_NOT_INCREASING);
    CHECK(contains(fj_last_error(), "waypoint 2") && w == NULL);
    t[2] = 0.5; /* repeated */
    CHECK(fj_trajectory_create(2, 4, t, q, NULL, NULL, &w) == FJ_STATUS_TIMES_NOT_INCREASING);
    CHECK(contains(fj_last_error(), "waypoint 2") && w == NULL);
    t[2] = NAN;
    CHECK(fj_trajectory_create(2, 4, t, q, NULL, NULL, &w) == FJ_STATUS_NON_FINITE_WAYPOINT);
    CHECK(contains(fj_last_error(), "waypoint 2") && contains(fj_last_error(), "times"));
    t[2] = 1.2;
    q[7] = NAN;
    CHECK(fj_trajectory_create(2, 4, t, q, NULL, NULL, &w) == FJ_STATUS_NON_FINITE_WAYPOINT);
    CHECK(contains(fj_last_error(), "waypoint 3") && contains(fj_last_error(), "positions"));
    q[7] = -0.3;
    double v[8] = {0, 0, 0, 0, INFINITY, 0, 0, 0};
    CHECK(fj_trajectory_create(2, 4, t, q, v, NULL, &w) == FJ_STATUS_NON_FINITE_WAYPOINT);
    CHECK(contains(fj_last_error(), "waypoint 2") && contains(fj_last_error(), "velocities"));
    CHECK(fj_trajectory_create(2, 1, t, q, NULL, NULL, &w) == FJ_STATUS_TOO_FEW_WAYPOINTS);
    CHECK(contains(fj_last_error(), "at least 2 waypoints"));
    CHECK(fj_trajectory_create(2, 0, t, q, NULL, NULL, &w) == FJ_STATUS_TOO_FEW_WAYPOINTS);
    CHECK(fj_trajectory_create(0, 4, t, q, NULL, NULL, &w) == FJ_STATUS_BAD_ARGUMENT);
    CHECK(fj_trajectory_create(2, 4, NULL, q, NULL, NULL, &w) == FJ_STATUS_BAD_POINTER);
    CHECK(contains(fj_last_error(), "times"));
    CHECK(fj_trajectory_create(2, 4, t, NULL, NULL, NULL, &w) == FJ_STATUS_BAD_POINTER);
    CHECK(contains(fj_last_error(), "positions"));
    CHECK(fj_trajectory_create(2, 4, t, q, NULL, NULL, NULL) == FJ_STATUS_BAD_POINTER);
    CHECK(w == NULL);
    CHECK(strcmp(fj_status_message(FJ_STATUS_TIMES_NOT_INCREASING), "unknown status") != 0);
    CHECK(strcmp(fj_status_message(FJ_STATUS_TOO_FEW_WAYPOINTS), "unknown status") != 0);
    CHECK(strcmp(fj_status_message(FJ_STATUS_NON_FINITE_WAYPOINT), "unknown status") != 0);
}

/* two_link at 1 kHz on its plant: from the scenario's start to 0.3 rad
 * away and back, tracked through fj_trajectory_sample's samples. */
static void two_link_tracks(void) {
    const FjModel *m = NULL;
    CHECK(fj_model_find("two_link", &m) == FJ_STATUS_OK);
    double q1[2], x1[2];
    CHECK(fj_model_constant(m, FJ_CONST_INITIAL_Q1, q1, 2) == FJ_STATUS_OK);
    const double t[3] = {0.0, 1.0, 2.0};
    const double q[6] = {q1[0], q1[1], q1[0] + 0.3, q1[1] - 0.3, q1[0], q1[1]};
    FjTrajectory *w = NULL;
    CHECK(fj_trajectory_create(2, 3, t, q, NULL, NULL, &w) == FJ_STATUS_OK);
    FjController *c = NULL;
    FjPlant *p = NULL;
    CHECK(fj_controller_create(m, NULL, 0, &c) == FJ_STATUS_OK);
    CHECK(fj_plant_create(m, &p) == FJ_STATUS_OK);
    double r[10], u[2], worst = 0.0;
    const double dt = 1e-3;
    for (int k = 0; k <= 4000; k++) {
        CHECK(fj_plant_state(p, q1, NULL, x1, NULL, 2) == FJ_STATUS_OK);
        CHECK(fj_trajectory_sample(w, k * dt, r, 10) == FJ_STATUS_OK);
        if (k == 0) {
            CHECK(fj_controller_reset(c, q1, x1, r, 2) == FJ_STATUS_OK);
        }
        if (k >= 2000) { /* the second half: at rest on the last waypoint */
            double e = hypot(q1[0] - r[0], q1[1] - r[1]);
            worst = e > worst ? e : worst;
        }
        CHECK(fj_controller_step(c, dt, q1, x1, r, u, 2) == FJ_STATUS_OK);
        CHECK(fj_plant_step(p, dt, 10, u, 2) == FJ_STATUS_OK);
    }
    printf("trajectory_check: two_link, second half max |e1| = %.3e rad\n", worst);
    CHECK(worst < 2e-4); /* measured 2.03e-5 rad */
    fj_plant_destroy(p);
    fj_controller_destroy(c);
    fj_trajectory_destroy(w);
}

int main(void) {
    rest_to_rest();
    quadratic();
    positions_only();
    bad_input();
    two_link_tracks();
    if (failures == 0) {
        printf("trajectory_check: ok\n");
        return 0;
    }
    return 1;
}
