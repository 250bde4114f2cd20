/* Q16.16 primitives without floating point: square roots and CORDIC trigonometry. */
#include <stdint.h>

#include "endless/scalar.h"

/* atan(2^-i) in Q2.30, i = 0..29 */
static const int32_t k_atan_q30[30] = {
    843314857, 497837829, 263043837, 133525159, 67021687, 33543516, 16775851, 8388437,
    4194283,   2097149,   1048576,   524288,    262144,   131072,   65536,    32768,
    16384,     8192,      4096,      2048,      1024,     512,      256,      128,
    64,        32,        16,        8,         4,        2};
#define K_CORDIC_GAIN_INV_Q30 652032874 /* prod 1/sqrt(1 + 2^-2i), i = 0..29 */
#define K_TWO_PI_Q30 6746518852LL
#define K_PI_Q30 3373259426LL
#define K_HALF_PI_Q30 1686629713LL
#define K_CORDIC_STEPS 30

/* floor(sqrt(v)) rounded to nearest, 32 iterations */
static uint64_t isqrt64_round(uint64_t v)
{
    uint64_t rem = v;
    uint64_t root = 0;
    uint64_t bit = (uint64_t)1 << 62;
    while (bit > rem) {
        bit >>= 2;
    }
    while (bit != 0u) {
        if (rem >= root + bit) {
            rem -= root + bit;
            root = (root >> 1) + bit;
        } else {
            root >>= 1;
        }
        bit >>= 2;
    }
    /* rem = v - root^2; round up when v >= root^2 + root + 1/2, i.e. rem > root */
    if (rem > root) {
        root += 1u;
    }
    return root;
}

endless_q16_t endless_q16_sqrt(endless_q16_t x, uint8_t *domain_err)
{
    if (x < 0) {
        if (domain_err != 0) {
            *domain_err = 1u;
        }
        return 0;
    }
    /* sqrt(x / 2^16) * 2^16 = sqrt(x * 2^16); at most sqrt(2^47) < 2^24: no overflow */
    return (endless_q16_t)isqrt64_round((uint64_t)x << 16);
}

endless_q16_t endless_q16_sqrt_acc(endless_acc_q16_t v, uint8_t *domain_err, uint8_t *overflow)
{
    if (v < 0) {
        if (domain_err != 0) {
            *domain_err = 1u;
        }
        return 0;
    }
    /* sqrt(v / 2^32) * 2^16 = sqrt(v) */
    uint64_t r = isqrt64_round((uint64_t)v);
    if (r > (uint64_t)INT32_MAX) {
        if (overflow != 0) {
            *overflow = 1u;
        }
        return ENDLESS_Q16_MAX;
    }
    return (endless_q16_t)r;
}

static int32_t q30_to_q16(int64_t v)
{
    return (int32_t)((v + 8192) >> 14);
}

void endless_q16_sincos(endless_q16_t angle_rad, endless_q16_t *sin_out, endless_q16_t *cos_out)
{
    int64_t z = ((int64_t)angle_rad * 16384) % K_TWO_PI_Q30; /* Q30, (-2pi, 2pi) */
    if (z > K_PI_Q30) {
        z -= K_TWO_PI_Q30;
    } else if (z < -K_PI_Q30) {
        z += K_TWO_PI_Q30;
    }
    int negate_cos = 0;
    if (z > K_HALF_PI_Q30) {
        z = K_PI_Q30 - z;
        negate_cos = 1;
    } else if (z < -K_HALF_PI_Q30) {
        z = -K_PI_Q30 - z;
        negate_cos = 1;
    }
    int64_t x = K_CORDIC_GAIN_INV_Q30;
    int64_t y = 0;
    for (int i = 0; i < K_CORDIC_STEPS; i++) {
        int64_t dx = y >> i;
        int64_t dy = x >> i;
        if (z >= 0) {
            x -= dx;
            y += dy;
            z -= k_atan_q30[i];
        } else {
            x += dx;
            y -= dy;
            z += k_atan_q30[i];
        }
    }
    if (sin_out != 0) {
        *sin_out = q30_to_q16(y);
    }
    if (cos_out != 0) {
        *cos_out = q30_to_q16(negate_cos ? -x : x);
    }
}

endless_q16_t endless_q16_atan2(endless_q16_t y_in, endless_q16_t x_in)
{
    if (x_in == 0 && y_in == 0) {
        return 0;
    }
    int64_t x = x_in;
    int64_t y = y_in;
    int64_t offset = 0;
    if (x < 0) {
        offset = (y >= 0) ? K_PI_Q30 : -K_PI_Q30;
        x = -x;
        y = -y;
    }
    /* use the full Q2.30 resolution whatever the magnitude of the inputs */
    while ((x < ((int64_t)1 << 29)) && (y < ((int64_t)1 << 29)) && (y > -((int64_t)1 << 29))) {
        x *= 2;
        y *= 2;
    }
    int64_t z = 0;
    for (int i = 0; i < K_CORDIC_STEPS; i++) {
        int64_t dx = y >> i;
        int64_t dy = x >> i;
        if (y >= 0) {
            x += dx;
            y -= dy;
            z += k_atan_q30[i];
        } else {
            x -= dx;
            y += dy;
            z -= k_atan_q30[i];
        }
    }
    z += offset;
    /* the result has the sign of y (pi for y = 0, x < 0): CORDIC's last-bit wobble around
     * 0 or +-pi must not flip it */
    if (y_in >= 0) {
        z = (z < 0) ? 0 : ((z > K_PI_Q30) ? K_PI_Q30 : z);
    } else {
        z = (z > 0) ? 0 : ((z < -K_PI_Q30) ? -K_PI_Q30 : z);
    }
    return q30_to_q16(z);
}
