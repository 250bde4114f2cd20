/* libFuzzer target of the trajectory CSV parser (firmware/core/src/traj.c, what endless-fw
 * --trajectory FILE reads): any text is refused with a line, a column and a reason, or gives
 * waypoints whose samples are finite or reported as not finite. Built and run by scripts/fuzz
 * --target traj (clang, -fsanitize=fuzzer,address,undefined). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "endless/fw/traj.h"

static void require(int ok)
{
    if (!ok) {
        __builtin_trap();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static endless_fw_waypoint_t wp[64];
    endless_fw_traj_t traj;
    endless_fw_csv_error_t err;
    memset(&err, 0xa5, sizeof err);
    const endless_status_t st =
        endless_fw_traj_parse_csv((const char *)data, size, wp, 64u, &traj, &err);
    if (st != ENDLESS_OK) {
        require(st == ENDLESS_E_RANGE || st == ENDLESS_E_NONFINITE);
        require(memchr(err.text, '\0', sizeof err.text) != NULL);
        require(err.line >= 1u && err.column >= 1u);
        return 0;
    }
    require(traj.kind == ENDLESS_FW_TRAJ_CSV && traj.n_wp >= 2u && traj.n_wp <= 64u);
    require(isfinite(traj.duration_s) && traj.duration_s > 0.0);
    require(traj.wp[0].t_s == 0.0);
    const double at[5] = {0.0, traj.duration_s / 3.0, traj.duration_s, -1.0, traj.duration_s + 1.0};
    for (int k = 0; k < 5; k++) {
        double pose[6];
        const endless_status_t s = endless_fw_traj_sample(&traj, at[k], pose);
        require(s == ENDLESS_OK || s == ENDLESS_E_NONFINITE);
        for (int j = 0; s == ENDLESS_OK && j < 6; j++) {
            require(isfinite(pose[j]));
        }
    }
    return 0;
}
