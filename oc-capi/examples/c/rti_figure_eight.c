/* The BlueROV2 solver in a C control loop: the closed loop of `oc bench` (SQP-RTI on the
 * figure-eight x = 2 sin(wt), y = 2 sin(wt) cos(wt), z = 1, w = 2 pi / 40, with a 10 N force
 * along inertial x, y and z that the controller does not know).
 *
 *   rti_figure_eight [STEPS [N [--trace]]]
 *
 * prints one summary line (position RMSE, RTI step time median and p99, feedback median) and with --trace one
 * CSV line per step (t, position, control), which the tests compare with the same loop in Rust.
 * Build (docs/embedding.md):
 *   cargo build --release -p oc-capi-lib
 *   cc -O2 -I oc-capi/include oc-capi/examples/c/rti_figure_eight.c \
 *      target/release/liboc_capi.a -lpthread -ldl -lm -o rti_figure_eight */
#define _POSIX_C_SOURCE 199309L
#include "oc_bluerov2.h" /* and, through it, oc_common.h (beside it in oc-capi/include/) */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NX OC_BLUEROV2_NX
#define NU OC_BLUEROV2_NU
#define NP OC_BLUEROV2_NP
#define NY OC_BLUEROV2_NY
#define NYN OC_BLUEROV2_NYN

static const double DT = 0.05;
static const double PI = 3.14159265358979323846;

/* The cost of `oc bench`: Table II's state weights, inputs 0.01 (forces) and 0.005 (yaw). */
static const double Q[NX] = {300, 300, 150, 10, 10, 150, 10, 10, 10, 10, 10, 10};
static const double R[NU] = {0.01, 0.01, 0.01, 0.005};

/* Stops the program with the solver's message when a call fails. */
static void check(int32_t rc, const oc_bluerov2_solver *s, const char *what) {
    if (rc < 0) {
        fprintf(stderr, "%s failed (%d): %s\n", what, rc, oc_bluerov2_last_error(s));
        exit(1);
    }
}

/* The reference at time t: the figure-eight with its velocity feed-forward (yaw 0). */
static void reference(double t, double y[NY]) {
    const double w = 2.0 * PI / 40.0;
    const double s = sin(w * t), c = cos(w * t);
    memset(y, 0, NY * sizeof(double));
    y[OC_BLUEROV2_Y_X] = 2.0 * s;
    y[OC_BLUEROV2_Y_Y] = 2.0 * s * c;
    y[OC_BLUEROV2_Y_Z] = 1.0;
    y[OC_BLUEROV2_Y_U] = 2.0 * w * c;
    y[OC_BLUEROV2_Y_V] = 2.0 * w * (c * c - s * s);
}

static void set_references(oc_bluerov2_solver *s, uint32_t n, double t0) {
    double y[NY];
    for (uint32_t k = 0; k < n; k++) {
        reference(t0 + k * DT, y);
        check(oc_bluerov2_set_reference(s, k, y, NY), s, "set_reference");
    }
    reference(t0 + n * DT, y);
    check(oc_bluerov2_set_terminal_reference(s, y, NYN), s, "set_terminal_reference");
}

/* R(phi, theta, psi)^T a: an inertial (NED) vector in the body frame. */
static void ned_to_body(const double x[NX], const double a[3], double out[3]) {
    const double sphi = sin(x[3]), cphi = cos(x[3]);
    const double sth = sin(x[4]), cth = cos(x[4]);
    const double spsi = sin(x[5]), cpsi = cos(x[5]);
    const double r[3][3] = {
        {cpsi * cth, cpsi * sth * sphi - spsi * cphi, cpsi * sth * cphi + spsi * sphi},
        {spsi * cth, spsi * sth * sphi + cpsi * cphi, spsi * sth * cphi - cpsi * sphi},
        {-sth, cth * sphi, cth * cphi},
    };
    for (int j = 0; j < 3; j++) {
        out[j] = r[0][j] * a[0] + r[1][j] * a[1] + r[2][j] * a[2];
    }
}

static double now_ms(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static int by_value(const void *a, const void *b) {
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    const int steps = argc > 1 ? atoi(argv[1]) : 800;
    const uint32_t n = argc > 2 ? (uint32_t)atoi(argv[2]) : 20;
    const int trace = argc > 3 && strcmp(argv[3], "--trace") == 0;
    if (steps <= 0 || n == 0) {
        fprintf(stderr, "usage: rti_figure_eight [STEPS [N [--trace]]]\n");
        return 2;
    }

    oc_config config;
    check(oc_bluerov2_config_default(&config, n, DT), NULL, "config_default");
    oc_bluerov2_solver *s = NULL;
    check(oc_bluerov2_create(&config, &s), NULL, "create");

    /* Diagonal weights, column-major. */
    static double w[NY * NY], wn[NYN * NYN];
    for (int i = 0; i < NX; i++) {
        w[i * NY + i] = Q[i];
        wn[i * NYN + i] = Q[i];
    }
    for (int i = 0; i < NU; i++) {
        w[(NX + i) * NY + NX + i] = R[i];
    }
    check(oc_bluerov2_set_weight_all(s, w, NY * NY), s, "set_weight_all");
    check(oc_bluerov2_set_terminal_weight(s, wn, NYN * NYN), s, "set_terminal_weight");

    double x[NX] = {0};
    double u[NU];
    double *t_rti = malloc((size_t)steps * sizeof(double));
    double *t_fb = malloc((size_t)steps * sizeof(double));
    if (t_rti == NULL || t_fb == NULL) {
        return 1;
    }
    double sq_err = 0.0;
    set_references(s, n, 0.0);
    check(oc_bluerov2_set_x0(s, x, NX), s, "set_x0");
    check(oc_bluerov2_cold_start(s), s, "cold_start");
    check(oc_bluerov2_prepare(s), s, "prepare");
    for (int step = 0; step < steps; step++) {
        const double t = step * DT;
        /* Feedback on the measurement, then prepare the next period. */
        const double t0 = now_ms();
        const int32_t status = oc_bluerov2_feedback(s, x, NX);
        check(status, s, "feedback");
        if (!oc_status_is_usable(status)) {
            fprintf(stderr, "step %d: the RTI step was not taken (status %d)\n", step, status);
            return 1;
        }
        const double t1 = now_ms();
        check(oc_bluerov2_get_first_control(s, u, NU), s, "get_first_control");
        check(oc_bluerov2_shift(s), s, "shift");
        set_references(s, n, t + DT);
        check(oc_bluerov2_prepare(s), s, "prepare");
        t_rti[step] = now_ms() - t0;
        t_fb[step] = t1 - t0;

        /* The plant: the model with 10 N along inertial x, y, z (in the body frame). */
        double p[NP];
        memcpy(p, OC_BLUEROV2_PARAM_DEFAULTS, sizeof p);
        const double f_ned[3] = {10.0, 10.0, 10.0};
        double f_body[3];
        ned_to_body(x, f_ned, f_body);
        p[OC_BLUEROV2_P_X_EXT] = f_body[0];
        p[OC_BLUEROV2_P_Y_EXT] = f_body[1];
        p[OC_BLUEROV2_P_Z_EXT] = f_body[2];
        double next[NX];
        check(oc_bluerov2_rk4_step(x, NX, u, NU, p, NP, DT, 4, next, NX), NULL, "rk4_step");
        memcpy(x, next, sizeof x);

        double r[NY];
        reference(t + DT, r);
        sq_err += pow(x[0] - r[0], 2) + pow(x[1] - r[1], 2) + pow(x[2] - r[2], 2);
        if (trace) {
            printf("%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", t + DT, x[0], x[1], x[2],
                   u[0], u[1], u[2], u[3]);
        }
    }
    qsort(t_rti, (size_t)steps, sizeof(double), by_value);
    qsort(t_fb, (size_t)steps, sizeof(double), by_value);
    printf("# N = %u, %d steps: position RMSE %.6f m, RTI step %.4f ms median, %.4f ms p99, "
           "feedback %.4f ms median\n",
           n, steps, sqrt(sq_err / steps), t_rti[steps / 2], t_rti[(int)(0.99 * (steps - 1))],
           t_fb[steps / 2]);
    free(t_rti);
    free(t_fb);
    oc_bluerov2_free(s);
    return 0;
}
