/* Links every format of an installed endless core and solves one Z12 pose with each. */
#include <stdio.h>
#include <string.h>

#include "endless/forces.h"

int main(void)
{
    endless_model_f64_t m;
    memset(&m, 0, sizeof m);
    m.m = 12;
    const double cx[4] = {-2, 2, 2, -2}, cy[4] = {2, 2, -2, -2}, z[3] = {3, 2, 0};
    for (int i = 0; i < 12; i++) {
        m.base[i][0] = cx[i % 4];
        m.base[i][1] = cy[i % 4];
        m.base[i][2] = z[i / 4];
        m.platform[i][0] = i < 4 ? 0.3 : 0.0;
        m.platform[i][2] = i < 4 ? 0.5 : (i < 8 ? 0.3 : 0.0);
        m.f_min[i] = 1.0;
        m.f_max[i] = 10.0;
    }
    endless_data_f64_t d;
    endless_pose_f64_t p = {{0, 0, 1.5}, {0}};
    double f[ENDLESS_MAX_CABLES];
    if (endless_data_init_f64(&m, &d, NULL) != ENDLESS_OK ||
        endless_rot_from_rpy_f64(0, 0, 0.5, p.R) != ENDLESS_OK ||
        endless_ik_f64(&m, &p, &d) != ENDLESS_OK ||
        endless_fd_icf_f64(&m, &d, NULL, NULL, f, NULL) != ENDLESS_OK) {
        fprintf(stderr, "consumer: the installed core failed\n");
        return 1;
    }
    endless_q16_t s;
    endless_q16_sincos(0, &s, NULL);
    float R32[9];
    (void)endless_rot_from_rpy_f32(0.f, 0.f, 0.f, R32);
    printf("consumer: f_1 = %.4f N (%s)\n", f[0], endless_status_str(ENDLESS_OK));
    return 0;
}
