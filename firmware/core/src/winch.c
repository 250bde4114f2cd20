/* Winch conversions and the RPDO gate (winch.h). */
#include "endless/fw/winch.h"

#include <math.h>

#define ENDLESS_PI 3.14159265358979323846

endless_status_t endless_fw_winch_init(const endless_image_winch_t *w, double max_length_m,
                                       double max_force_n, endless_fw_winch_t *out)
{
    if (w == NULL || out == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!isfinite(w->drum_radius_m) || !isfinite(w->gear_ratio) || !isfinite(w->rated_torque_nm) ||
        !isfinite(max_length_m) || !isfinite(max_force_n)) {
        return ENDLESS_E_NONFINITE;
    }
    if (w->drum_radius_m <= 0.0 || w->gear_ratio <= 0.0 || w->rated_torque_nm <= 0.0 ||
        w->encoder_counts_per_rev <= 0 || max_length_m <= 0.0 || max_force_n <= 0.0) {
        return ENDLESS_E_RANGE;
    }
    const double cpm =
        (double)w->encoder_counts_per_rev * w->gear_ratio / (2.0 * ENDLESS_PI * w->drum_radius_m);
    const double max_cnt = round(max_length_m * cpm);
    if (!isfinite(cpm) || !(max_cnt < 2147483647.0)) {
        return ENDLESS_E_RANGE;
    }
    out->counts_per_m = cpm;
    out->permille_per_n = w->drum_radius_m / w->gear_ratio / w->rated_torque_nm * 1000.0;
    out->max_length_m = max_length_m;
    out->max_force_n = max_force_n;
    out->max_cnt = (int32_t)max_cnt;
    out->pos_sign = 1;
    out->torque_sign = 1;
    out->home_cnt = 0;
    return ENDLESS_OK;
}

endless_status_t endless_fw_winch_set_profile(endless_fw_winch_t *w, const endless_image_drive_t *d)
{
    if (w == NULL || d == NULL) {
        return ENDLESS_E_ARG;
    }
    const int64_t far = (int64_t)d->home_cnt + ((d->polarity & ENDLESS_IMAGE_REVERSE_POSITION) != 0u
                                                    ? -(int64_t)w->max_cnt
                                                    : (int64_t)w->max_cnt);
    if (far > INT32_MAX || far < INT32_MIN) {
        return ENDLESS_E_RANGE;
    }
    w->pos_sign = (d->polarity & ENDLESS_IMAGE_REVERSE_POSITION) != 0u ? -1 : 1;
    w->torque_sign = (d->polarity & ENDLESS_IMAGE_REVERSE_TORQUE) != 0u ? -1 : 1;
    w->home_cnt = d->home_cnt;
    return ENDLESS_OK;
}

endless_status_t endless_fw_winch_counts(const endless_fw_winch_t *w, double length_m, int32_t *cnt)
{
    if (w == NULL || cnt == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!isfinite(length_m)) {
        return ENDLESS_E_NONFINITE;
    }
    if (length_m < 0.0 || length_m > w->max_length_m) {
        return ENDLESS_E_RANGE;
    }
    const double c = round(length_m * w->counts_per_m);
    if (!(c >= 0.0 && c <= (double)w->max_cnt)) {
        return ENDLESS_E_RANGE;
    }
    *cnt = (int32_t)((int64_t)w->home_cnt + (int64_t)w->pos_sign * (int64_t)c);
    return ENDLESS_OK;
}

endless_status_t endless_fw_winch_length(const endless_fw_winch_t *w, int32_t cnt, double *length_m)
{
    if (w == NULL || length_m == NULL || !(w->counts_per_m > 0.0)) {
        return ENDLESS_E_ARG;
    }
    *length_m = (double)w->pos_sign * ((double)cnt - (double)w->home_cnt) / w->counts_per_m;
    return ENDLESS_OK;
}

endless_status_t endless_fw_winch_torque(const endless_fw_winch_t *w, double force_n,
                                         int16_t *permille, uint8_t *saturated)
{
    if (w == NULL || permille == NULL) {
        return ENDLESS_E_ARG;
    }
    /* CiA 402: positive counts are a longer cable, so the torque that holds a pulling cable
     * (it would pay the cable out) is negative */
    const double p = -round(force_n * w->permille_per_n);
    if (!isfinite(force_n) || !isfinite(p)) {
        return ENDLESS_E_NONFINITE;
    }
    const double lim = (double)ENDLESS_CANOPEN_TORQUE_PERMILLE_MAX;
    uint8_t sat = 0;
    double q = p;
    if (q > lim) {
        q = lim;
        sat = 1;
    } else if (q < -lim) {
        q = -lim;
        sat = 1;
    }
    *permille = (int16_t)(w->torque_sign < 0 ? -q : q);
    if (saturated != NULL) {
        *saturated = sat;
    }
    return ENDLESS_OK;
}

static int cw_known(uint16_t cw_brake)
{
    const uint16_t cw = (uint16_t)(cw_brake & ~ENDLESS_CIA402_CW_BRAKE);
    return cw == ENDLESS_CIA402_CW_DISABLE_VOLTAGE || cw == ENDLESS_CIA402_CW_SHUTDOWN ||
           cw == ENDLESS_CIA402_CW_SWITCH_ON || cw == ENDLESS_CIA402_CW_ENABLE_OPERATION ||
           cw == ENDLESS_CIA402_CW_QUICK_STOP || cw == ENDLESS_CIA402_CW_FAULT_RESET;
}

endless_status_t endless_fw_winch_rpdo(const endless_fw_winch_t *w, uint8_t node, uint8_t fd,
                                       uint16_t cw, double length_m, double force_n,
                                       endless_can_frame_t *frame, uint8_t *saturated)
{
    if (w == NULL || frame == NULL || !cw_known(cw)) {
        return ENDLESS_E_ARG;
    }
    if (!isfinite(force_n)) {
        return ENDLESS_E_NONFINITE;
    }
    if (force_n < 0.0 || force_n > w->max_force_n) {
        return ENDLESS_E_RANGE;
    }
    endless_canopen_rpdo1_t v;
    endless_status_t st = endless_fw_winch_counts(w, length_m, &v.target_pos_cnt);
    if (st != ENDLESS_OK) {
        return st;
    }
    uint8_t sat = 0;
    st = endless_fw_winch_torque(w, force_n, &v.torque_offset_permille, &sat);
    if (st != ENDLESS_OK) {
        return st;
    }
    v.controlword = cw;
    st = endless_canopen_encode_rpdo1(node, &v, fd, frame);
    if (st != ENDLESS_OK) {
        return st;
    }
    if (saturated != NULL) {
        *saturated = sat;
    }
    return ENDLESS_OK;
}

endless_status_t endless_fw_winch_quick_stop(const endless_fw_winch_t *w, double max_accel_mps2,
                                             uint16_t *option, uint32_t *decel_cnt_s2)
{
    if (w == NULL || option == NULL || decel_cnt_s2 == NULL) {
        return ENDLESS_E_ARG;
    }
    if (!isfinite(max_accel_mps2)) {
        return ENDLESS_E_NONFINITE;
    }
    const double d = round(max_accel_mps2 * w->counts_per_m);
    if (!(max_accel_mps2 > 0.0) || !(d >= 1.0 && d <= 4294967295.0)) {
        return ENDLESS_E_RANGE;
    }
    *option = ENDLESS_FW_QUICK_STOP_OPTION;
    *decel_cnt_s2 = (uint32_t)d;
    return ENDLESS_OK;
}
