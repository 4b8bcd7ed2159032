/* Hover recovery with the LQR: build, fly 2 s, check for every error. */
#include <stdio.h>

#include "quad.h"

int main(void) {
    static QuadParamsF32 params; /* caller-provided memory, no allocator */
    static QuadLqrF32 lqr;
    enum QuadStatus s;

    s = quad_params_preset_f32(&params, sizeof params, QUAD_AIRFRAME_BELKHEIRI2012);
    if (s == QUAD_STATUS_OK) s = quad_lqr_init_f32(&lqr, sizeof lqr, &params, NULL);
    QuadReferenceF32 ref;
    const float target[3] = {0.0f, 0.0f, 2.0f};
    if (s == QUAD_STATUS_OK) s = quad_reference_hover_f32(&target, 0.0f, &ref);
    float w[4];
    if (s == QUAD_STATUS_OK) s = quad_params_hover_f32(&params, &w);
    if (s != QUAD_STATUS_OK) {
        printf("setup failed: %s\n", quad_status_str((int)s));
        return 1;
    }

    QuadStateF32 x = {{0.5f, 0.0f, 1.5f}, {0}, {0.2f, 0.0f, 0.0f}, {0}};
    float cmd[4] = {w[0], w[1], w[2], w[3]};
    for (unsigned k = 0; k < 2000 && s == QUAD_STATUS_OK; k++) {
        if (k % 5 == 0) { /* the controller at 200 Hz */
            QuadCommandF32 c;
            s = quad_lqr_update_f32(&lqr, 1e-3f * (float)k, &x, &ref, &c);
            for (int i = 0; i < 4; i++) cmd[i] = c.rotor_speeds[i];
        }
        /* Here a firmware sends cmd to the motors; we integrate the plant. */
        QuadStateF32 next;
        if (s == QUAD_STATUS_OK) s = quad_plant_step_f32(&params, &x, &w, &cmd, 1e-3f, &next, &w);
        x = next;
    }
    if (s != QUAD_STATUS_OK) {
        printf("flight failed: %s\n", quad_status_str((int)s));
        return 1;
    }
    printf("after 2 s: x = %.4f, z = %.4f m, roll = %.5f rad\n", x.position[0], x.position[2],
           x.euler[0]);
    return 0;
}
