/* The rollmpc C API from C: build the estimator and the MPC from the paper's presets, run a
 * few samples of a hard left turn, show how an error reads, and time the MPC step.
 *
 *   cc -O2 -I crates/rollmpc-ffi/include examples/c/example.c -L target/release -lrollmpc \
 *      -Wl,-rpath,$PWD/target/release -o example && ./example
 *
 * Prints one "key value" pair per line (tests/c_example.rs reads them). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rollmpc.h"

static int check(int code, const char *what) {
    if (code != ROLLMPC_OK) {
        fprintf(stderr, "%s failed: code %d: %s\n", what, code, rollmpc_last_error());
        exit(1);
    }
    return code;
}

static double now_s(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(void) {
    RollmpcVehicleParams veh;
    RollmpcMpcTuning tune;
    RollmpcEstimatorTuning est_tune;
    check(rollmpc_vehicle_params_paper_equinox(&veh), "vehicle preset");
    check(rollmpc_mpc_tuning_paper(0, &tune), "MPC preset");
    check(rollmpc_estimator_tuning_paper(0, &est_tune), "estimator preset");
    printf("version %s\n", rollmpc_version());

    /* a bad parameter: a code and a message naming the field */
    RollmpcVehicleParams bad = veh;
    bad.h_cg = -0.5;
    RollmpcMpc *mpc = NULL;
    int code = rollmpc_mpc_new(&bad, &tune, &mpc);
    printf("bad_parameter_code %d\n", code);
    printf("bad_parameter_message %s\n", rollmpc_last_error());
    printf("bad_parameter_handle_is_null %d\n", mpc == NULL);

    RollmpcEstimator *est = NULL;
    check(rollmpc_mpc_new(&veh, &tune, &mpc), "rollmpc_mpc_new");
    check(rollmpc_estimator_new(&veh, &est_tune, &est), "rollmpc_estimator_new");

    /* 0.5 s of a hard left turn at 22 m/s (9 m/s²), sensors at 100 Hz, the MPC every 20 ms */
    double roll = 0.0;
    RollmpcMpcOutput out;
    memset(&out, 0, sizeof out);
    for (int k = 0; k < 50; k++) {
        RollmpcEstimatorInput e = {0.01, 0.0, 9.0 + 9.81 * 0.08, 0.41, 22.0, -0.5, 0.0, 0.0, 0.0};
        check(rollmpc_estimator_update(est, &e, 1, &roll), "rollmpc_estimator_update");
        if (k % 2 == 0) {
            RollmpcMpcInput in = {22.0, -0.5, 0.41, roll, 0.0, 0.09, {0, 0, 0, 0}, {0, 0, 0, 0}, 0.0, 0, 0.0, 0};
            check(rollmpc_mpc_step(mpc, &in, 1, &out), "rollmpc_mpc_step");
        }
    }
    printf("roll_estimate %.17g\n", roll);
    printf("status %s\n", rollmpc_status_name(out.status));
    printf("ri_predicted_first %.17g\n", out.ri_predicted_first);
    for (int w = 0; w < 4; w++) printf("torque_adjustment_%d %.17g\n", w, out.torque_adjustment[w]);

    /* one fixed state, the same the Rust test feeds the core directly */
    RollmpcMpc *fresh = NULL;
    check(rollmpc_mpc_new(&veh, &tune, &fresh), "rollmpc_mpc_new");
    RollmpcMpcInput fixed = {22.0, -0.4, 0.35, 0.07, 0.05, 0.06, {100, 100, 100, 100}, {0, 0, 0, 0}, 0.0, 0, 0.0, 0};
    check(rollmpc_mpc_step(fresh, &fixed, 1, &out), "rollmpc_mpc_step");
    for (int w = 0; w < 4; w++) printf("fixed_torque_%d %.17g\n", w, out.torque[w]);
    printf("fixed_slack %.17g\n", out.slack);

    /* a NaN in the control loop (strict = 0): no error, status degraded, torques finite */
    fixed.yaw_rate = 0.0 / 0.0;
    code = rollmpc_mpc_step(fresh, &fixed, 0, &out);
    printf("nan_code %d\n", code);
    printf("nan_status %s\n", rollmpc_status_name(out.status));
    printf("nan_torque_finite %d\n", out.torque[0] == out.torque[0] && out.torque[3] == out.torque[3]);
    code = rollmpc_mpc_step(fresh, &fixed, 1, &out);
    printf("nan_strict_code %d\n", code);
    printf("nan_strict_message %s\n", rollmpc_last_error());
    printf("null_code %d\n", rollmpc_mpc_step(NULL, &fixed, 0, &out));

    /* the cost of one step, a state moving a little each call */
    enum { N = 2000 };
    static double dt[N];
    for (int k = 0; k < N; k++) {
        RollmpcMpcInput in = {22.0, -0.4, 0.35 + 1e-4 * (k % 50), 0.07, 0.05, 0.06, {0, 0, 0, 0}, {0, 0, 0, 0}, 0.0, 0, 0.0, 0};
        double t0 = now_s();
        rollmpc_mpc_step(mpc, &in, 0, &out);
        dt[k] = now_s() - t0;
    }
    qsort(dt, N, sizeof dt[0], cmp_double);
    printf("step_us_p50 %.2f\n", 1e6 * dt[N / 2]);
    printf("step_us_p99 %.2f\n", 1e6 * dt[N * 99 / 100]);

    rollmpc_mpc_free(mpc);
    rollmpc_mpc_free(fresh);
    rollmpc_estimator_free(est);
    return 0;
}
