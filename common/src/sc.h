/* Private: the number format this translation unit is compiled for.
 *
 * Every source of the core is compiled three times, with ENDLESS_FMT_F64, ENDLESS_FMT_F32
 * or ENDLESS_FMT_Q16 defined by the build. This header selects sc_t (scalar), acc_t
 * (accumulator) and the sc_* / acc_* operations, and defines ENDLESS_SFX/ENDLESS_S/ENDLESS_A
 * so that ENDLESS_N(name) names this format's symbols. Include it after the public headers.
 *
 * Arithmetic that can overflow in Q16.16 takes a sc_flags_t *: the q16 operations saturate
 * and set a bit there, the floating-point ones ignore it (and the compiler drops it). A public
 * function starts with flags = 0 and turns any bit into ENDLESS_E_OVERFLOW before it returns. */
#ifndef ENDLESS_SRC_SC_H
#define ENDLESS_SRC_SC_H

#include <stdint.h>

#include "endless/detail/tmpl.h"
#include "endless/scalar.h"

typedef uint32_t sc_flags_t;
#define SC_OVERFLOW 1u
#define SC_DIV0 2u
#define SC_DOMAIN 4u

#if defined(ENDLESS_FMT_F64)
#include "sc_f64.h"
#elif defined(ENDLESS_FMT_F32)
#include "sc_f32.h"
#elif defined(ENDLESS_FMT_Q16)
#include "sc_q16.h"
#else
#error "compile with one of ENDLESS_FMT_F64, ENDLESS_FMT_F32, ENDLESS_FMT_Q16"
#endif

static inline sc_t sc_abs(sc_t a)
{
    return (a < SC_ZERO) ? sc_neg(a) : a;
}
static inline sc_t sc_max(sc_t a, sc_t b)
{
    return (a > b) ? a : b;
}
static inline sc_t sc_min(sc_t a, sc_t b)
{
    return (a < b) ? a : b;
}

/* dot product of two 3-vectors, accumulated then narrowed once */
static inline sc_t sc_dot3(sc_flags_t *fl, const sc_t a[3], const sc_t b[3])
{
    acc_t s = acc_mac(fl, acc_zero(), a[0], b[0]);
    s = acc_mac(fl, s, a[1], b[1]);
    s = acc_mac(fl, s, a[2], b[2]);
    return acc_get(fl, s);
}

/* c = a x b */
static inline void sc_cross3(sc_flags_t *fl, const sc_t a[3], const sc_t b[3], sc_t c[3])
{
    c[0] = acc_get(fl, acc_mac(fl, acc_mac(fl, acc_zero(), a[1], b[2]), sc_neg(a[2]), b[1]));
    c[1] = acc_get(fl, acc_mac(fl, acc_mac(fl, acc_zero(), a[2], b[0]), sc_neg(a[0]), b[2]));
    c[2] = acc_get(fl, acc_mac(fl, acc_mac(fl, acc_zero(), a[0], b[1]), sc_neg(a[1]), b[0]));
}

#endif
