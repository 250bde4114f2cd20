/* Winch conversions and the RPDO gate.
 *
 * Convention (docs/can-protocol.md):
 *   counts_per_m     = encoder_counts_per_rev * gear_ratio / (2 pi drum_radius)
 *   position [counts] = home_cnt + pos_sign * round(cable length [m] * counts_per_m)
 *                                                                   (0x607A, 0x6064)
 *   torque offset [per mille] = -round(f * drum_radius / gear_ratio / rated_torque * 1000),
 *                               saturated to [-1000, 1000]          (0x60B2)
 * so the drive's position is the cable length in counts from home_cnt, the count at zero
 * cable length (the calibration's, endless_fw_calibrate, or the profile's for pre-homed
 * drives) and the torque offset is the motor torque that holds force f: with
 * the CiA 402 sign, positive counts = longer cable, a cable pulling with f > 0 needs a
 * negative (reeling-in) torque.
 *
 * Every RPDO the firmware sends is made by endless_fw_winch_rpdo, which refuses a
 * non-finite or out-of-range length or force and an unknown controlword: no such value can
 * reach a drive. */
#ifndef ENDLESS_FW_WINCH_H
#define ENDLESS_FW_WINCH_H

#include <stdint.h>

#include "endless/protocol/canopen.h"
#include "endless/image.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    double counts_per_m;   /* > 0 */
    double permille_per_n; /* drum_radius / gear_ratio / rated_torque * 1000 */
    double max_length_m;   /* longest cable length the gate lets through */
    double max_force_n;    /* largest force the gate lets through (f_max of the cable) */
    int32_t max_cnt;       /* round(max_length_m * counts_per_m) */
    int8_t pos_sign;       /* drive profile: +1 counts grow paying out, -1 reeling in */
    int8_t torque_sign;    /* +1 positive torque pays out, -1 reels in */
    int32_t home_cnt;      /* the drive's count at zero cable length */
} endless_fw_winch_t;

/* The drive profile's polarities and home count (endless_fw_winch_init sets +1, +1, 0).
 * Returns ENDLESS_OK, ENDLESS_E_ARG (NULL), ENDLESS_E_RANGE (home_cnt +- max_cnt does not fit
 * an int32: w untouched). Start-up. */
endless_status_t endless_fw_winch_set_profile(endless_fw_winch_t *w,
                                              const endless_image_drive_t *d);

/* From an image winch, the cable's longest possible length [m] (> 0) and f_max [N] (> 0).
 * Returns ENDLESS_OK, ENDLESS_E_ARG (NULL), ENDLESS_E_NONFINITE, ENDLESS_E_RANGE (a parameter
 * <= 0, or max_length_m * counts_per_m beyond int32). out untouched on error. Start-up. */
endless_status_t endless_fw_winch_init(const endless_image_winch_t *w, double max_length_m,
                                       double max_force_n, endless_fw_winch_t *out);

/* Cable length [m] -> position counts. Returns ENDLESS_OK, ENDLESS_E_ARG, ENDLESS_E_NONFINITE,
 * ENDLESS_E_RANGE (length < 0 or > max_length_m); *cnt untouched on error. Control loop. */
endless_status_t endless_fw_winch_counts(const endless_fw_winch_t *w, double length_m,
                                         int32_t *cnt);

/* Position counts -> cable length [m]. Returns ENDLESS_OK, ENDLESS_E_ARG. Control loop. */
endless_status_t endless_fw_winch_length(const endless_fw_winch_t *w, int32_t cnt,
                                         double *length_m);

/* Force [N] -> torque offset [per mille] (the holding torque, -f r / g), saturated to [-1000,
 * 1000]; *saturated (may be NULL) = 1 when it was. Returns ENDLESS_OK, ENDLESS_E_ARG,
 * ENDLESS_E_NONFINITE (*permille untouched). Control loop. */
endless_status_t endless_fw_winch_torque(const endless_fw_winch_t *w, double force_n,
                                         int16_t *permille, uint8_t *saturated);

/* The RPDO gate: RPDO1 for node with controlword cw (one of the ENDLESS_CIA402_CW_*
 * commands, with or without ENDLESS_CIA402_CW_BRAKE), the target of cable length length_m [m] and
 * the feed-forward of force_n [N] (in [0, max_force_n]; the torque saturates as in
 * endless_fw_winch_torque, *saturated may be NULL). fd sets the FD flag. Returns ENDLESS_OK,
 * ENDLESS_E_ARG (NULL, bad node, unknown controlword), ENDLESS_E_NONFINITE, ENDLESS_E_RANGE (length
 * or force out of range); frame untouched on error (nothing to send). Control loop. */
endless_status_t endless_fw_winch_rpdo(const endless_fw_winch_t *w, uint8_t node, uint8_t fd,
                                       uint16_t cw, double length_m, double force_n,
                                       endless_can_frame_t *frame, uint8_t *saturated);

/* 0x605A quick stop option code: 6, decelerate on the quick stop ramp and stay in QUICK STOP
 * ACTIVE (the power stage stays on and holds the cable; docs/safety.md) */
#define ENDLESS_FW_QUICK_STOP_OPTION 6u

/* The drive-level quick stop objects the start-up writes to each drive: *option for 0x605A and
 * *decel_cnt_s2 for 0x6085 (quick stop deceleration [counts/s^2]) = round(max_accel_mps2 x
 * counts_per_m), the winch's acceleration limit, so that every drive brakes at its winch's
 * limit. Returns ENDLESS_OK, ENDLESS_E_ARG (NULL), ENDLESS_E_NONFINITE, ENDLESS_E_RANGE
 * (max_accel_mps2 <= 0 or the deceleration outside [1, 2^32 - 1]). Start-up. */
endless_status_t endless_fw_winch_quick_stop(const endless_fw_winch_t *w, double max_accel_mps2,
                                             uint16_t *option, uint32_t *decel_cnt_s2);

#ifdef __cplusplus
}
#endif

#endif
