/* Private: the floating-point formats of sc.h (f64 and f32). The including header defines
 * sc_t, acc_t (the same type), SC_FP_BITS_T (an unsigned integer of its size), SC_FP_BIAS and
 * SC_FP_MANT_BITS (exponent bias and mantissa width), and names the libm functions of its
 * precision (SC_FP_SQRT, SC_FP_SIN, SC_FP_COS, SC_FP_ATAN2, SC_FP_FABS). (<tgmath.h> would
 * pick them by type, but newlib's needs the complex functions, which it lacks.) */
#include <math.h>
#include <string.h>

/* compile-time constant from a literal */
#define SC_C(x) ((sc_t)(x))
#define SC_ZERO ((sc_t)0)
#define SC_ONE ((sc_t)1)

static inline int sc_isfinite(sc_t a)
{
    return isfinite(a);
}
static inline sc_t sc_from_int(int32_t i)
{
    return (sc_t)i;
}
static inline sc_t sc_neg(sc_t a)
{
    return -a;
}
static inline sc_t sc_add(sc_flags_t *fl, sc_t a, sc_t b)
{
    (void)fl;
    return a + b;
}
static inline sc_t sc_sub(sc_flags_t *fl, sc_t a, sc_t b)
{
    (void)fl;
    return a - b;
}
static inline sc_t sc_mul(sc_flags_t *fl, sc_t a, sc_t b)
{
    (void)fl;
    return a * b;
}
static inline sc_t sc_div(sc_flags_t *fl, sc_t a, sc_t b)
{
    (void)fl;
    return a / b;
}
static inline sc_t sc_half(sc_t a)
{
    return (sc_t)0.5 * a;
}
static inline sc_t sc_sqrt(sc_flags_t *fl, sc_t a)
{
    (void)fl;
    return SC_FP_SQRT(a);
}
static inline void sc_sincos(sc_t a, sc_t *s, sc_t *c)
{
    *s = SC_FP_SIN(a);
    *c = SC_FP_COS(a);
}
static inline sc_t sc_atan2(sc_t y, sc_t x)
{
    return SC_FP_ATAN2(y, x);
}
/* 2^e for e in the normal exponent range, built from its bits (ldexp is a library call,
 * and the scalings of the force distribution are on the control loop's path) */
static inline sc_t sc_pow2(int e)
{
    SC_FP_BITS_T bits = (SC_FP_BITS_T)(e + SC_FP_BIAS) << SC_FP_MANT_BITS;
    sc_t r;
    memcpy(&r, &bits, sizeof r);
    return r;
}
/* a * 2^e, e in [-60, 60] (exact); floor/ceil variants only matter for q16 */
static inline sc_t sc_ldexp(sc_flags_t *fl, sc_t a, int e)
{
    (void)fl;
    return a * sc_pow2(e);
}
static inline sc_t sc_ldexp_floor(sc_t a, int e)
{
    return a * sc_pow2(e);
}
static inline sc_t sc_ldexp_ceil(sc_t a, int e)
{
    return a * sc_pow2(e);
}
/* reciprocal, to multiply by (one division for the three components of a vector) */
typedef sc_t rcp_t;
static inline rcp_t sc_recip(sc_flags_t *fl, sc_t x)
{
    (void)fl;
    return SC_ONE / x;
}
static inline sc_t sc_mul_rcp(sc_flags_t *fl, sc_t a, rcp_t r)
{
    (void)fl;
    return a * r;
}

static inline acc_t acc_zero(void)
{
    return SC_ZERO;
}
static inline acc_t acc_of(sc_t a)
{
    return a;
}
static inline acc_t acc_mac(sc_flags_t *fl, acc_t s, sc_t a, sc_t b)
{
    (void)fl;
    return s + a * b;
}
static inline acc_t acc_add(sc_flags_t *fl, acc_t s, acc_t a)
{
    (void)fl;
    return s + a;
}
static inline acc_t acc_sub(sc_flags_t *fl, acc_t s, acc_t a)
{
    (void)fl;
    return s - a;
}
static inline sc_t acc_get(sc_flags_t *fl, acc_t s)
{
    (void)fl;
    return s;
}
static inline sc_t acc_div(sc_flags_t *fl, acc_t s, sc_t d)
{
    (void)fl;
    return s / d;
}
static inline sc_t acc_sqrt(sc_flags_t *fl, acc_t s)
{
    (void)fl;
    return SC_FP_SQRT(s);
}
static inline acc_t acc_scale(sc_flags_t *fl, acc_t s, sc_t k)
{
    (void)fl;
    return s * k;
}
static inline acc_t acc_abs(acc_t s)
{
    return SC_FP_FABS(s);
}
/* smallest squared cable length accepted by ik [m^2] */
#define SC_LEN_MIN_SQ ((acc_t)1e-12)
/* a / b for b > 0, for reporting ratios only */
static inline sc_t acc_ratio(acc_t a, acc_t b)
{
    return (sc_t)(a / b);
}
/* Cholesky factor arithmetic (see sc_q16.h for why it is a type of its own) */
typedef sc_t fac_t;
typedef sc_t facc_t;
typedef sc_t sacc_t;
static inline facc_t facc_from_acc(sc_flags_t *fl, acc_t g, int e)
{
    (void)fl;
    (void)e;
    return g;
}
static inline facc_t facc_msub(sc_flags_t *fl, facc_t s, fac_t a, fac_t b)
{
    (void)fl;
    return s - a * b;
}
static inline fac_t facc_sqrt(sc_flags_t *fl, facc_t d)
{
    (void)fl;
    return SC_FP_SQRT(d);
}
static inline fac_t facc_div(sc_flags_t *fl, facc_t s, fac_t l)
{
    (void)fl;
    return s / l;
}
/* multiply by the reciprocal of a diagonal entry of L (q16 divides instead) */
static inline fac_t facc_rcp(sc_flags_t *fl, fac_t l)
{
    (void)fl;
    return SC_ONE / l;
}
static inline fac_t facc_mul_rcp(sc_flags_t *fl, facc_t s, fac_t r)
{
    (void)fl;
    return s * r;
}
static inline sc_t sacc_mul_rcp(sc_flags_t *fl, sacc_t s, fac_t r)
{
    (void)fl;
    return s * r;
}
static inline sacc_t sacc_of(sc_t v)
{
    return v;
}
static inline sacc_t sacc_msub(sc_flags_t *fl, sacc_t s, fac_t l, sc_t z)
{
    (void)fl;
    return s - l * z;
}
static inline sc_t sacc_div(sc_flags_t *fl, sacc_t s, fac_t l)
{
    (void)fl;
    return s / l;
}
/* the floating-point factor needs no scaling (its exponent does that): e = 0 */
static inline int acc_exp2_even(acc_t g)
{
    (void)g;
    return 0;
}
#define SC_CHOL_SCALED 0
