/* Private: Q16.16 format of sc.h.
 *
 * Scaling: sc_t is Q16.16 (raw / 2^16), acc_t is Q32.32 (raw / 2^32) in int64, so that a
 * product of two sc_t is exact in acc_t and sums of up to 2^15 such products of magnitude
 * below 2^15 cannot overflow. Every narrowing rounds to nearest and saturates to
 * [INT32_MIN, INT32_MAX], setting SC_OVERFLOW; division by zero saturates and sets SC_DIV0.
 * Right shifts of negative values are arithmetic (GCC and Clang define it; the build checks
 * it with a static assertion; listed in docs/misra.md). */
#include <limits.h>

#include "endless/scalar.h"

#define ENDLESS_SFX _q16
#define ENDLESS_S endless_q16_t
#define ENDLESS_A endless_acc_q16_t

typedef int32_t sc_t;
typedef int64_t acc_t;

_Static_assert((-3 >> 1) == -2, "arithmetic right shift of negative values is required");

/* compile-time constant from a literal (folded by the compiler: no floating point at run time) */
#define SC_C(x) ((sc_t)((x)*65536.0 + (((x) >= 0) ? 0.5 : -0.5)))
#define SC_ZERO ((sc_t)0)
#define SC_ONE ((sc_t)65536)

static inline int sc_isfinite(sc_t a)
{
    (void)a;
    return 1;
}
static inline sc_t sc_from_int(int32_t i)
{
    return endless_q16_from_int(i);
}

static inline sc_t sc_sat(sc_flags_t *fl, int64_t v)
{
    if (v > (int64_t)INT32_MAX) {
        *fl |= SC_OVERFLOW;
        return INT32_MAX;
    }
    if (v < (int64_t)INT32_MIN) {
        *fl |= SC_OVERFLOW;
        return INT32_MIN;
    }
    return (sc_t)v;
}

/* -INT32_MIN saturates silently to INT32_MAX (1 LSB): values that large never reach it */
static inline sc_t sc_neg(sc_t a)
{
    return (a == INT32_MIN) ? INT32_MAX : -a;
}
static inline sc_t sc_add(sc_flags_t *fl, sc_t a, sc_t b)
{
    return sc_sat(fl, (int64_t)a + b);
}
static inline sc_t sc_sub(sc_flags_t *fl, sc_t a, sc_t b)
{
    return sc_sat(fl, (int64_t)a - b);
}
static inline sc_t sc_mul(sc_flags_t *fl, sc_t a, sc_t b)
{
    return sc_sat(fl, ((int64_t)a * b + 32768) >> 16);
}
static inline int64_t sc_div_round(int64_t n, int64_t d)
{
    /* round half away from zero; |n| < 2^62 and d != 0 guaranteed by the callers */
    int64_t q = n / d;
    int64_t r = n % d;
    int64_t ar = (r < 0) ? -r : r;
    int64_t ad = (d < 0) ? -d : d;
    if (2 * ar >= ad) {
        q += ((n < 0) == (d < 0)) ? 1 : -1;
    }
    return q;
}
static inline sc_t sc_div(sc_flags_t *fl, sc_t a, sc_t b)
{
    if (b == 0) {
        *fl |= SC_DIV0;
        return (a >= 0) ? INT32_MAX : INT32_MIN;
    }
    return sc_sat(fl, sc_div_round((int64_t)a * 65536, b));
}
static inline sc_t sc_half(sc_t a)
{
    return (sc_t)((a + (a >= 0 ? 1 : 0)) / 2);
}
static inline sc_t sc_sqrt(sc_flags_t *fl, sc_t a)
{
    uint8_t dom = 0;
    sc_t r = endless_q16_sqrt(a, &dom);
    if (dom != 0u) {
        *fl |= SC_DOMAIN;
    }
    return r;
}
static inline void sc_sincos(sc_t a, sc_t *s, sc_t *c)
{
    endless_q16_sincos(a, s, c);
}
static inline sc_t sc_atan2(sc_t y, sc_t x)
{
    return endless_q16_atan2(y, x);
}

/* a * 2^e for e in [-31, 31]: left shifts saturate (SC_OVERFLOW), right shifts round to
 * nearest (sc_ldexp), towards -inf (floor) or towards +inf (ceil). */
static inline sc_t sc_ldexp(sc_flags_t *fl, sc_t a, int e)
{
    if (e >= 0) {
        return sc_sat(fl, (int64_t)a * ((int64_t)1 << e));
    }
    return (sc_t)(((int64_t)a + ((int64_t)1 << (-e - 1))) >> -e);
}
static inline sc_t sc_ldexp_floor(sc_t a, int e)
{
    if (e >= 0) {
        sc_flags_t ignored = 0;
        return sc_ldexp(&ignored, a, e);
    }
    return (sc_t)((int64_t)a >> -e);
}
static inline sc_t sc_ldexp_ceil(sc_t a, int e)
{
    if (e >= 0) {
        sc_flags_t ignored = 0;
        return sc_ldexp(&ignored, a, e);
    }
    return (sc_t)(-((-(int64_t)a) >> -e));
}

/* Reciprocal in Q.30 (int64): 2^46 / x_raw, so that a * (1/x) with |a| <= |x| stays below
 * 2^46 and keeps about 30 bits; x <= 0 sets SC_DIV0 (callers pass lengths > 0). */
typedef int64_t rcp_t;
static inline rcp_t sc_recip(sc_flags_t *fl, sc_t x)
{
    if (x <= 0) {
        *fl |= SC_DIV0;
        return 0;
    }
    return (((int64_t)1 << 46) + x / 2) / x;
}
static inline sc_t sc_mul_rcp(sc_flags_t *fl, sc_t a, rcp_t r)
{
    int64_t p;
    if (__builtin_mul_overflow((int64_t)a, r, &p)) {
        *fl |= SC_OVERFLOW;
        return ((a < 0) != (r < 0)) ? INT32_MIN : INT32_MAX;
    }
    return sc_sat(fl, (p + ((int64_t)1 << 29)) >> 30);
}

/* Accumulator: exact Q32.32 sums. acc_mac detects int64 overflow (never reached for the
 * magnitudes the model limits allow, but checked rather than assumed). */
static inline acc_t acc_zero(void)
{
    return 0;
}
static inline acc_t acc_of(sc_t a)
{
    return (acc_t)a * 65536;
}
static inline acc_t acc_add(sc_flags_t *fl, acc_t s, acc_t a)
{
    acc_t r;
    if (__builtin_add_overflow(s, a, &r)) {
        *fl |= SC_OVERFLOW;
        return (a > 0) ? INT64_MAX : INT64_MIN;
    }
    return r;
}
static inline acc_t acc_sub(sc_flags_t *fl, acc_t s, acc_t a)
{
    acc_t r;
    if (__builtin_sub_overflow(s, a, &r)) {
        *fl |= SC_OVERFLOW;
        return (a < 0) ? INT64_MAX : INT64_MIN;
    }
    return r;
}
static inline acc_t acc_mac(sc_flags_t *fl, acc_t s, sc_t a, sc_t b)
{
    return acc_add(fl, s, (int64_t)a * b);
}
static inline sc_t acc_get(sc_flags_t *fl, acc_t s)
{
    if (s > INT64_MAX - 32768) {
        *fl |= SC_OVERFLOW;
        return INT32_MAX;
    }
    return sc_sat(fl, (s + 32768) >> 16);
}
/* Q32.32 / Q16.16 = Q16.16 */
static inline sc_t acc_div(sc_flags_t *fl, acc_t s, sc_t d)
{
    if (d == 0) {
        *fl |= SC_DIV0;
        return (s >= 0) ? INT32_MAX : INT32_MIN;
    }
    return sc_sat(fl, sc_div_round(s, d));
}
static inline sc_t acc_sqrt(sc_flags_t *fl, acc_t s)
{
    uint8_t dom = 0;
    uint8_t ovf = 0;
    sc_t r = endless_q16_sqrt_acc(s, &dom, &ovf);
    if (dom != 0u) {
        *fl |= SC_DOMAIN;
    }
    if (ovf != 0u) {
        *fl |= SC_OVERFLOW;
    }
    return r;
}
/* s * k for k in Q16.16: product of Q32.32 and Q16.16 kept in Q32.32 (k <= 1 in use) */
static inline acc_t acc_scale(sc_flags_t *fl, acc_t s, sc_t k)
{
    acc_t hi = s >> 16;
    acc_t lo = s & 0xFFFF;
    acc_t r;
    if (__builtin_mul_overflow(hi, (acc_t)k, &r)) {
        *fl |= SC_OVERFLOW;
        return ((s < 0) != (k < 0)) ? INT64_MIN : INT64_MAX;
    }
    return acc_add(fl, r, (lo * k + 32768) >> 16);
}
static inline acc_t acc_abs(acc_t s)
{
    return (s < 0) ? ((s == INT64_MIN) ? INT64_MAX : -s) : s;
}
/* smallest squared cable length accepted by ik: (2^-15 m)^2 in Q32.32 */
#define SC_LEN_MIN_SQ ((acc_t)4)
/* a / b for b > 0 in Q16.16, for reporting ratios only (saturates silently) */
static inline sc_t acc_ratio(acc_t a, acc_t b)
{
    if (b <= 0) {
        return 0;
    }
    for (int i = 0;
         i < 20 && (a > ((acc_t)1 << 46) || a < -((acc_t)1 << 46) || b > ((acc_t)1 << 46)); i++) {
        a /= 2;
        b /= 2;
    }
    if (b == 0) {
        return 0;
    }
    sc_flags_t ignored = 0;
    return sc_sat(&ignored, (a * 65536) / b);
}
/* Cholesky factor arithmetic. A Q16.16 factor of an ill-conditioned A^T A (Z12 has pivot
 * ratios near 1e-4) costs several per cent of force accuracy, so the factor is computed on
 * G / 2^e (largest diagonal in [1/4, 1), every |L_ij| <= 1) in Q1.30 (fac_t, int32) with
 * Q2.60 sums (facc_t, int64). The triangular solves keep Q16.16 unknowns and accumulate
 * L * z in Q17.46 (sacc_t, int64). Every narrowing saturates and sets SC_OVERFLOW. */
typedef int32_t fac_t;
typedef int64_t facc_t;
typedef int64_t sacc_t;
static inline facc_t facc_from_acc(sc_flags_t *fl, acc_t g, int e)
{
    /* Q32.32 -> Q2.60 of g / 2^e: multiply the raw value by 2^(28 - e) */
    int sh = 28 - e;
    if (sh >= 0) {
        acc_t lim = INT64_MAX >> sh;
        if (g > lim || g < -lim) {
            *fl |= SC_OVERFLOW;
            return (g > 0) ? INT64_MAX : INT64_MIN;
        }
        return g * ((acc_t)1 << sh);
    }
    if (sh < -62) {
        return 0;
    }
    return (g + ((acc_t)1 << (-sh - 1))) >> -sh;
}
static inline facc_t facc_msub(sc_flags_t *fl, facc_t s, fac_t a, fac_t b)
{
    return acc_sub(fl, s, (int64_t)a * b);
}
/* sqrt of a Q2.60 raw value is the Q1.30 raw root: the same integer square root as for the
 * Q32.32 -> Q16.16 case */
static inline fac_t facc_sqrt(sc_flags_t *fl, facc_t d)
{
    return acc_sqrt(fl, d);
}
/* Q2.60 / Q1.30 = Q1.30: the same raw division as acc_div */
static inline fac_t facc_div(sc_flags_t *fl, facc_t s, fac_t l)
{
    return acc_div(fl, s, l);
}
/* the "reciprocal" of a diagonal entry is the entry itself: q16 divides with exact rounding
 * (a Q1.30 reciprocal would cost accuracy where the pivots are small) */
static inline fac_t facc_rcp(sc_flags_t *fl, fac_t l)
{
    (void)fl;
    return l;
}
static inline fac_t facc_mul_rcp(sc_flags_t *fl, facc_t s, fac_t r)
{
    return facc_div(fl, s, r);
}
static inline sc_t sacc_div(sc_flags_t *fl, sacc_t s, fac_t l);
static inline sc_t sacc_mul_rcp(sc_flags_t *fl, sacc_t s, fac_t r)
{
    return sacc_div(fl, s, r);
}
static inline sacc_t sacc_of(sc_t v)
{
    return (sacc_t)v * ((sacc_t)1 << 30);
}
static inline sacc_t sacc_msub(sc_flags_t *fl, sacc_t s, fac_t l, sc_t z)
{
    return acc_sub(fl, s, (int64_t)l * z);
}
/* Q17.46 / Q1.30 = Q16.16: the same raw division as acc_div */
static inline sc_t sacc_div(sc_flags_t *fl, sacc_t s, fac_t l)
{
    return acc_div(fl, s, l);
}
#define SC_CHOL_SCALED 1
/* even e with g / 2^e in [1/4, 1), for g > 0 in Q32.32 */
static inline int acc_exp2_even(acc_t g)
{
    int bits = 0;
    for (acc_t v = g; v > 0 && bits < 64; v >>= 1) {
        bits++;
    }
    int k = bits - 32; /* g / 2^32 in [2^(k-1), 2^k) */
    return (k % 2 == 0) ? k : k + 1;
}
