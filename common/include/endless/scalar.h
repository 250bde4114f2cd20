/* The three number formats of the core and the Q16.16 primitives.
 *
 *   suffix  scalar (S)          accumulator (A)        where
 *   _f64    double              double                 host reference, Linux boards
 *   _f32    float               float                  boards with a single-precision FPU
 *   _q16    int32_t, Q16.16     int64_t, Q32.32        boards without an FPU
 *
 * The Cholesky factor has a type of its own (endless_fac_*_t): Q1.30 in the q16 build,
 * because a Q16.16 factor of an ill-conditioned A^T A loses most of the force accuracy.
 *
 * Q16.16: value = raw / 65536, range [-32768, 32768 - 2^-16], resolution 2^-16 = 1.53e-5.
 * The accumulator of the q16 build holds exact sums of products of two Q16.16 numbers
 * (Q32.32 in int64); it is narrowed to Q16.16 once, with rounding and saturation. */
#ifndef ENDLESS_SCALAR_H
#define ENDLESS_SCALAR_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef double endless_f64_t;
typedef float endless_f32_t;
typedef int32_t endless_q16_t;
typedef double endless_acc_f64_t;
typedef float endless_acc_f32_t;
typedef int64_t endless_acc_q16_t;
/* Cholesky factor entries (linalg.h): the q16 build keeps them in Q1.30 (int32) after
 * scaling the matrix so that its largest diagonal entry is in (1/4, 1]. */
typedef double endless_fac_f64_t;
typedef float endless_fac_f32_t;
typedef int32_t endless_fac_q16_t;

#define ENDLESS_Q16_ONE ((endless_q16_t)65536)
#define ENDLESS_Q16_MAX ((endless_q16_t)INT32_MAX)
#define ENDLESS_Q16_MIN ((endless_q16_t)INT32_MIN)

/* Q16.16 from an integer. Scaling: i * 2^16. Overflow: saturates for |i| > 32767 (the only
 * caller-visible saturation of this header; use endless_q16_from_f64 to be told). */
static inline endless_q16_t endless_q16_from_int(int32_t i)
{
    if (i > 32767) {
        return ENDLESS_Q16_MAX;
    }
    if (i < -32768) {
        return ENDLESS_Q16_MIN;
    }
    return (endless_q16_t)(i * 65536);
}

/* Host-side conversions (they use floating point: never called by the q16 core itself).
 * endless_q16_from_f64 rounds to nearest; returns 0 and stores the value, or -1 when x is
 * not finite or out of range (the output then holds the saturated value, 0 for NaN). */
static inline int endless_q16_from_f64(double x, endless_q16_t *out)
{
    if (!(x == x)) {
        *out = 0;
        return -1;
    }
    double s = x * 65536.0;
    if (s >= 2147483647.5) {
        *out = ENDLESS_Q16_MAX;
        return -1;
    }
    if (s < -2147483648.5) {
        *out = ENDLESS_Q16_MIN;
        return -1;
    }
    s += (s >= 0.0) ? 0.5 : -0.5;
    *out = (endless_q16_t)s;
    return 0;
}

static inline double endless_q16_to_f64(endless_q16_t q)
{
    return (double)q / 65536.0;
}

/* Square root of a Q16.16 value. x < 0 gives 0 and sets *domain_err to 1 (else untouched).
 * Exact to 1 LSB (round to nearest). Bounded: 32 iterations. Callable anywhere. */
endless_q16_t endless_q16_sqrt(endless_q16_t x, uint8_t *domain_err);

/* Square root of a Q32.32 accumulator value, returned as Q16.16 (sqrt(2^32 v) = 2^16 sqrt v).
 * v < 0 sets *domain_err and gives 0; a result above Q16.16 range saturates and sets
 * *overflow. Round to nearest. Bounded: 32 iterations. */
endless_q16_t endless_q16_sqrt_acc(endless_acc_q16_t v, uint8_t *domain_err, uint8_t *overflow);

/* sin and cos of an angle in radians (Q16.16, any value: reduced modulo 2 pi).
 * CORDIC in Q2.30, 30 iterations; error <= 2^-16 (1 LSB of the result) plus the angle's own
 * quantisation. Bounded time; no floating point. Either output pointer may be NULL. */
void endless_q16_sincos(endless_q16_t angle_rad, endless_q16_t *sin_out, endless_q16_t *cos_out);

/* atan2(y, x) in radians, Q16.16 in [-pi, pi]; atan2(0, 0) = 0. CORDIC vectoring in Q2.30
 * after normalising the inputs; error <= 2 LSB. Bounded time; no floating point. */
endless_q16_t endless_q16_atan2(endless_q16_t y, endless_q16_t x);

#ifdef __cplusplus
}
#endif

#endif
