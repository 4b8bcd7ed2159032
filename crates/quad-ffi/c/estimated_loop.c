/*
 * The LQR flying on the error-state EKF's estimate, from C through the
 * quad C ABI: the Belkheiri airframe, the plant (quad_plant_step) at
 * 1 kHz, a simulated IMU at 1 kHz (gyro: the true body rates; accelerometer:
 * the thrust the last command achieves over the mass, along body z) that
 * propagates the EKF, mocap poses of the true state at 100 Hz fused into
 * it, and the LQR at 200 Hz on the EKF's state (Euler angles continued
 * from its last estimate). 3 s from 0.3 m and 0.1 rad off the set point
 * (0, 0, 2) m, yaw 0.5 rad. tests/c_closed_loop.rs flies the same loop in
 * Rust and compares bit for bit (build with -ffp-contract=off).
 *
 * Build with -DQUAD_F32 for float, else double. Exit status 0 on success.
 * With -DQUAD_DEVICE (and -DQUAD_F32) it is the bare-metal program of
 * device.c: no C library, the figures printed as exact hex floats only;
 * scripts/test-ffi runs it under QEMU and tests/c_closed_loop.rs holds its
 * output to the same Rust loop (QUAD_FFI_DEVICE_ESTIMATED_LOG).
 */
#include "quad.h"

#ifdef QUAD_DEVICE
/* Bare metal (device.c): memcpy and memset are the Rust library's. */
void *memcpy(void *, const void *, size_t);
void *memset(void *, int, size_t);
void device_puts(const char *s);
void device_put_uint(uint32_t v);
#define NAN __builtin_nanf("")
#else
#include <math.h>
#include <stdio.h>
#include <string.h>
#endif

#ifdef QUAD_F32
typedef float real;
#define S(name) name##_f32
#define SS(name) name##F32
#define R(x) ((float)(x))
#define SCALAR "f32"
#else
typedef double real;
#define S(name) name##_f64
#define SS(name) name##F64
#define R(x) ((double)(x))
#define SCALAR "f64"
#endif

#ifdef QUAD_DEVICE
static void say(const char *s) { device_puts(s); }

/* A float as the hex float `0x<m>p<e>` (the value m 2^e, m an integer),
 * exact, in the form tests/c_closed_loop.rs reads (`%a` without printf). */
static void say_hex_float(float v) {
    union {
        float f;
        uint32_t u;
    } b = {v};
    uint32_t frac = b.u & 0x7fffffu, bexp = (b.u >> 23) & 0xffu;
    uint32_t m = bexp == 0 ? frac : (frac | 0x800000u);
    int e = bexp == 0 ? -149 : (int)bexp - 150;
    char buf[12];
    int i = 11;
    buf[i] = 0;
    do {
        buf[--i] = "0123456789abcdef"[m & 0xf];
        m >>= 4;
    } while (m != 0);
    say(b.u >> 31 ? "-0x" : "0x");
    say(&buf[i]);
    say(e < 0 ? "p-" : "p");
    device_put_uint((uint32_t)(e < 0 ? -e : e));
}

static void say_uint(unsigned v) { device_put_uint(v); }
#else
static void say(const char *s) { fputs(s, stdout); }
static void say_uint(unsigned v) { printf("%u", v); }
#endif

static int check(enum QuadStatus s, const char *what) {
    if (s != QUAD_STATUS_OK) {
        say("FAIL: ");
        say(what);
        say(": ");
        say(quad_status_str((int)s));
        say("\n");
        return 1;
    }
    return 0;
}

static void hex(const char *name, const real *v, int n) {
    say("hex ");
    say(name);
    for (int i = 0; i < n; i++) {
#ifdef QUAD_DEVICE
        say(" ");
        say_hex_float(v[i]);
#else
        printf(" %a", (double)v[i]);
#endif
    }
    say("\n");
}

int main(void) {
    static SS(QuadParams) params;
    static SS(QuadLqr) lqr;
    static SS(QuadEskf) eskf;
    static SS(QuadSupervisor) sup;
    if (check(S(quad_params_preset)(&params, sizeof params, QUAD_AIRFRAME_BELKHEIRI2012),
              "params"))
        return 1;
    if (check(S(quad_lqr_init)(&lqr, sizeof lqr, &params, NULL), "lqr init")) return 1;
    real mass;
    if (check(S(quad_params_mass)(&params, &mass), "mass")) return 1;

    SS(QuadReference) ref;
    const real target[3] = {R(0), R(0), R(2.0)};
    if (check(S(quad_reference_hover)(&target, R(0.5), &ref), "reference")) return 1;

    SS(QuadState) x;
    memset(&x, 0, sizeof x);
    for (int i = 0; i < 3; i++) x.position[i] = ref.position[i];
    x.position[0] += R(0.3);
    x.position[1] += -R(0.2);
    x.position[2] += R(0.3);
    x.euler[0] = R(0.1);
    x.euler[1] = R(-0.1);
    x.euler[2] = ref.yaw + R(0.1);

    /* The filter starts on the truth with the default configuration. */
    SS(QuadEskfConfig) config;
    if (check(S(quad_eskf_config_default)(&config), "config")) return 1;
    if (check(S(quad_eskf_init)(&eskf, sizeof eskf, &config, &x), "eskf init")) return 1;

    const real dt = R(1e-3);
    const unsigned steps = 3000, every = 5, pose_every = 10;
    real w[4], cmd[4], thrust = R(0);
    if (check(S(quad_params_hover)(&params, &w), "hover")) return 1;
    memcpy(cmd, w, sizeof w);
    SS(QuadState) est = x;
    unsigned accepted = 0, rejected = 0, resets = 0;

    for (unsigned k = 0; k < steps; k++) {
        real t = dt * R((double)k);
        if (k % every == 0) {
            SS(QuadState) e;
            if (check(S(quad_eskf_state)(&eskf, &est.euler, &e, NULL), "eskf state")) return 1;
            est = e;
            SS(QuadCommand) c;
            if (check(S(quad_lqr_update)(&lqr, t, &est, &ref, &c), "lqr update")) return 1;
            memcpy(cmd, c.rotor_speeds, sizeof cmd);
            thrust = c.achieved[0];
        }
        SS(QuadState) x2;
        real w2[4];
        if (check(S(quad_plant_step)(&params, &x, &w, &cmd, dt, &x2, &w2), "plant step"))
            return 1;
        x = x2;
        memcpy(w, w2, sizeof w);
        const real accel[3] = {R(0), R(0), thrust / mass};
        if (check(S(quad_eskf_propagate)(&eskf, &x.rates, &accel, dt), "propagate")) return 1;
        if ((k + 1) % pose_every == 0) {
            real q[4];
            SS(QuadFusion) f;
            if (check(S(quad_state_attitude)(&x, &q), "attitude")) return 1;
            if (check(S(quad_eskf_fuse_pose)(&eskf, &x.position, &q, &f), "fuse pose"))
                return 1;
            if (f.outcome == QUAD_FUSION_OUTCOME_ACCEPTED) accepted++;
            else if (f.outcome == QUAD_FUSION_OUTCOME_REJECTED) rejected++;
            else resets++;
        }
    }

    SS(QuadState) final_est;
    SS(QuadEskfDeviations) dev;
    SS(QuadEskfNominal) nominal;
    SS(QuadEstimatorHealth) health;
    if (check(S(quad_eskf_state)(&eskf, &est.euler, &final_est, &dev), "eskf state") ||
        check(S(quad_eskf_nominal)(&eskf, &nominal), "nominal") ||
        check(S(quad_eskf_health)(&eskf, &health), "health"))
        return 1;

    /* A GPS fix 20 m off and a barometer 20 m off are rejected, a GPS
     * velocity of the truth is fused; the GPS's innovation lifts the
     * filter's NIS average past the supervisor's bound: reason 6. */
    SS(QuadFusion) gps, vel, baro;
    const real far[3] = {x.position[0] + R(20), x.position[1], x.position[2]};
    const real v0[3] = {x.velocity[0], x.velocity[1], x.velocity[2]};
    if (check(S(quad_eskf_fuse_gps_position)(&eskf, &far, &gps), "gps") ||
        check(S(quad_eskf_fuse_gps_velocity)(&eskf, &v0, &vel), "gps velocity") ||
        check(S(quad_eskf_fuse_baro)(&eskf, x.position[2] - R(20), &baro), "baro"))
        return 1;
    SS(QuadEstimatorHealth) after;
    SS(QuadCommand) sc;
    SS(QuadSupervisorStatus) st;
    if (check(S(quad_eskf_health)(&eskf, &after), "health") ||
        check(S(quad_supervisor_init)(&sup, sizeof sup, &params, NULL, NULL, NULL),
              "supervisor init") ||
        check(S(quad_supervisor_set_estimator_health)(&sup, &health), "set health") ||
        check(S(quad_supervisor_update)(&sup, R(3.0), &final_est, &ref, &sc), "supervisor") ||
        check(S(quad_supervisor_status)(&sup, &st), "status"))
        return 1;
    const unsigned reason_before = st.last_reason;
    if (check(S(quad_supervisor_set_estimator_health)(&sup, &after), "set health") ||
        check(S(quad_supervisor_update)(&sup, R(3.005), &final_est, &ref, &sc), "supervisor") ||
        check(S(quad_supervisor_status)(&sup, &st), "status"))
        return 1;

#ifdef QUAD_DEVICE
    say("[lqr on ekf] from C (f32, Cortex-M4F), 3 s, plant and IMU 1 kHz, mocap 100 Hz, LQR 200 Hz\n");
#else
    real dx = x.position[0] - ref.position[0], dy = x.position[1] - ref.position[1],
         dz = x.position[2] - ref.position[2];
    real ex = final_est.position[0] - x.position[0], ey = final_est.position[1] - x.position[1],
         ez = final_est.position[2] - x.position[2];
    printf("[lqr on ekf] from C (%s), 3 s, plant and IMU 1 kHz, mocap 100 Hz, LQR 200 Hz\n",
           SCALAR);
    printf("  final position error  %.3e m\n", (double)sqrt((double)(dx * dx + dy * dy + dz * dz)));
    printf("  final estimate error  %.3e m (sigma %.3e m)\n",
           (double)sqrt((double)(ex * ex + ey * ey + ez * ez)), (double)dev.position[0]);
    printf("  poses: %u accepted, %u rejected, %u resets\n", accepted, rejected, resets);
    printf("  gps %u (nis %.3g), gps velocity %u, baro %u\n", gps.outcome, (double)gps.nis,
           vel.outcome, baro.outcome);
    printf("  supervisor: switch reason %u before the GPS fix, %u after (%u on the fallback)\n",
           reason_before, st.last_reason, st.active);
    printf("  sizeof eskf %u B\n", (unsigned)sizeof eskf);
#endif
    hex("state", &x.position[0], 12);
    hex("estimate", &final_est.position[0], 12);
    hex("deviations", &dev.position[0], 15);
    hex("nominal", &nominal.position[0], 16);
    const real h[4] = {health.nis_per_dof, health.position_sigma, health.attitude_sigma,
                       after.nis_per_dof};
    hex("health", h, 4);
    const real verdicts[3] = {gps.nis, vel.nis, baro.nis};
    hex("verdicts", verdicts, 3);
    const unsigned counts[9] = {accepted,    rejected,
                                resets,      gps.outcome,
                                vel.outcome, baro.outcome,
                                after.consecutive_rejections, reason_before,
                                st.last_reason};
    say("counts");
    for (int i = 0; i < 9; i++) {
        say(" ");
        say_uint(counts[i]);
    }
    say("\n");

    /* Refusals come back as codes; a failed init leaves no filter. */
    const real zero3[3] = {R(0), R(0), R(0)};
    SS(QuadFusion) f;
    if (S(quad_eskf_propagate)(&eskf, &zero3, &zero3, R(0)) != QUAD_STATUS_INVALID_ARGUMENT ||
        S(quad_eskf_fuse_baro)(&eskf, (real)NAN, &f) != QUAD_STATUS_NON_FINITE ||
        S(quad_eskf_init)(&eskf, 8, NULL, &x) != QUAD_STATUS_BUFFER_TOO_SMALL ||
        S(quad_eskf_init)(&eskf, sizeof eskf, NULL, NULL) != QUAD_STATUS_NULL_POINTER ||
        S(quad_eskf_state)(&eskf, NULL, &final_est, NULL) != QUAD_STATUS_NOT_INITIALIZED) {
        say("FAIL: bad arguments not refused\n");
        return 1;
    }
    say("C ESTIMATED LOOP PASS\n");
    return 0;
}
