/*
 * The firmware self-test's LQR hover recovery, flown from C through the
 * quad C ABI: the Belkheiri airframe, the centralized LQR with the
 * thesis's weights (gain by the CARE at init), the plant (quad_plant_step,
 * RK4 with motor lag) at 1 kHz, the LQR at 200 Hz with zero-order hold,
 * 5 s from 1 m and 0.3 rad off the set point (0, 0, 2) m, yaw 0.5 rad.
 * The same loop as quad_selftest::hover_recovery, statement for statement,
 * so it reproduces the Rust run bit for bit (build with -ffp-contract=off:
 * a fused multiply-add would round differently).
 *
 * Build with -DQUAD_F32 for float, else double. Prints the firmware's
 * figures and, for the bit-for-bit check, the final state in hex floats.
 * Exit status 0 on success.
 */
#include "quad.h"

#ifdef QUAD_DEVICE
/* Bare metal (device.c): no C library. memcpy and memset are the Rust
 * library's; sqrt and fabs are FPU instructions. */
void *memcpy(void *, const void *, size_t);
void *memset(void *, int, size_t);
void device_puts(const char *s);
void device_put_hex(uint32_t v);
void device_put_uint(uint32_t v);
#define sqrtf __builtin_sqrtf
#define fabsf __builtin_fabsf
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
#define SQRT sqrtf
#define FABS fabsf
#define SCALAR "f32"
#else
typedef double real;
#define S(name) name##_f64
#define SS(name) name##F64
#define R(x) ((double)(x))
#define SQRT sqrt
#define FABS fabs
#define SCALAR "f64"
#endif

/* Rust's f32/f64 max: the other operand when one is NaN. */
static real max_r(real a, real b) { return a > b ? a : (b != b ? a : b); }

static real norm3(const real a[3], const real b[3]) {
    /* nalgebra's norm: sqrt of the sum of squares, in order from zero. */
    real s = R(0);
    for (int i = 0; i < 3; i++) {
        real d = a[i] - b[i];
        s += d * d;
    }
    return SQRT(s);
}

/* quad_control::reference::wrap_angle for the yaw errors of this run
 * (|a| < 3 pi; the Rust one takes an exact fmod for any size). */
static real wrap_angle(real a) {
    const real pi = R(3.14159265358979323846264338327950288);
    const real two_pi = R(6.28318530717958647692528676655900577);
    if (a <= -pi) a += two_pi;
    else if (a > pi) a -= two_pi;
    return a;
}

#ifdef QUAD_DEVICE
static void say(const char *s) { device_puts(s); }
#else
static void say(const char *s) { fputs(s, stdout); }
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

#ifdef QUAD_DEVICE
/* The device prints exact bits; scripts/test-ffi formats them as the
 * firmware does. */
static void figure(const char *name, float v) {
    union {
        float f;
        uint32_t u;
    } b = {v};
    say("bits ");
    say(name);
    say(" ");
    device_put_hex(b.u);
    say("\n");
}

static void count(const char *name, unsigned v) {
    say("count ");
    say(name);
    say(" ");
    device_put_uint(v);
    say("\n");
}
#endif

int main(void) {
    static SS(QuadParams) params;
    static SS(QuadLqr) lqr;
    if (check(S(quad_params_preset)(&params, sizeof params, QUAD_AIRFRAME_BELKHEIRI2012),
              "params"))
        return 1;
    if (check(S(quad_lqr_init)(&lqr, sizeof lqr, &params, NULL), "lqr init")) return 1;

    SS(QuadReference) ref;
    const real target[3] = {R(0), R(0), R(2.0)};
    if (check(S(quad_reference_hover)(&target, R(0.5), &ref), "reference")) return 1;

    SS(QuadState) x;
    memset(&x, 0, sizeof x);
    for (int i = 0; i < 3; i++) x.position[i] = ref.position[i];
    x.position[0] += R(1);
    x.position[1] += -R(1);
    x.position[2] += R(1);
    x.euler[0] = R(0.3);
    x.euler[1] = R(-0.3);
    x.euler[2] = ref.yaw + R(0.3);

    const real dt = R(1e-3);
    const unsigned steps = 5000, every = 5;
    const real settle_radius = R(0.05);
    real w[4], cmd[4];
    if (check(S(quad_params_hover)(&params, &w), "hover")) return 1;
    memcpy(cmd, w, sizeof w);

    real max_tilt, settle_time = R(0);
    if (check(S(quad_state_tilt)(&x, &max_tilt), "tilt")) return 1;
    if (norm3(x.position, ref.position) > settle_radius) settle_time = dt;
    unsigned saturated = 0, updates = 0;

    for (unsigned k = 0; k < steps; k++) {
        real t = dt * R((double)k);
        if (k % every == 0) {
            SS(QuadCommand) c;
            if (check(S(quad_lqr_update)(&lqr, t, &x, &ref, &c), "lqr update")) return 1;
            memcpy(cmd, c.rotor_speeds, sizeof cmd);
            updates++;
            if (c.limits != 0) saturated++;
        }
        SS(QuadState) x2;
        real w2[4];
        if (check(S(quad_plant_step)(&params, &x, &w, &cmd, dt, &x2, &w2), "plant step"))
            return 1;
        x = x2;
        memcpy(w, w2, sizeof w);
        real tilt;
        if (check(S(quad_state_tilt)(&x, &tilt), "tilt")) return 1;
        max_tilt = max_r(max_tilt, tilt);
        if (norm3(x.position, ref.position) > settle_radius) settle_time = dt * R((double)(k + 1));
    }

    real pos_err = norm3(x.position, ref.position);
    real vel_err = norm3(x.velocity, ref.velocity);
    real att_err = max_r(max_r(FABS(x.euler[0]), FABS(x.euler[1])),
                         FABS(wrap_angle(x.euler[2] - ref.yaw)));

#ifdef QUAD_DEVICE
    say("[lqr] hover recovery from C (f32, Cortex-M4F), 5 s, plant 1 kHz, controller 200 Hz\n");
    figure("final_position_error", pos_err);
    figure("final_attitude_error", att_err);
    figure("max_tilt", max_tilt);
    figure("settle_time", settle_time);
    figure("final_speed_error", vel_err);
    count("saturated", saturated);
    count("updates", updates);
    count("sizeof_params", (unsigned)sizeof params);
    count("sizeof_lqr", (unsigned)sizeof lqr);
#else
    printf("[lqr] hover recovery from C (%s), 5 s, plant 1 kHz, controller 200 Hz\n", SCALAR);
    printf("  final position error  %.3e m\n", (double)pos_err);
    printf("  final attitude error  %.3e rad\n", (double)att_err);
    printf("  max tilt              %.4f rad\n", (double)max_tilt);
    printf("  settled (5 cm) at     %.3f s; final speed error %.3e m/s\n", (double)settle_time,
           (double)vel_err);
    printf("  %u plant steps, %u updates, %u saturated\n", steps, updates, saturated);
    printf("  sizeof params %u B, lqr %u B\n", (unsigned)sizeof params, (unsigned)sizeof lqr);
    /* Exact figures for the bit-for-bit comparison. */
    printf("hex position_error %a\n", (double)pos_err);
    printf("hex max_tilt %a\n", (double)max_tilt);
    printf("hex state");
    const real *xs = &x.position[0];
    for (int i = 0; i < 12; i++) printf(" %a", (double)xs[i]);
    printf("\n");

#endif

    /* Refusals come back as codes, never as a crash. */
    SS(QuadCommand) c;
    SS(QuadState) bad = x;
    bad.velocity[0] = (real)NAN;
    if (S(quad_lqr_update)(&lqr, R(0), &bad, &ref, &c) != QUAD_STATUS_NON_FINITE ||
        S(quad_lqr_update)(NULL, R(0), &x, &ref, &c) != QUAD_STATUS_NULL_POINTER ||
        S(quad_lqr_init)(&lqr, 8, &params, NULL) != QUAD_STATUS_BUFFER_TOO_SMALL) {
        say("FAIL: bad arguments not refused\n");
        return 1;
    }
    say("C CLOSED LOOP PASS\n");
    return 0;
}
