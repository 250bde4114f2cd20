/* Includes the template named by ENDLESS_TEMPLATE once per number format (internal).
 * No include guard on purpose: every public module header includes it once. */
#include "endless/detail/tmpl.h"
#include "endless/scalar.h"

#define ENDLESS_SFX _f64
#define ENDLESS_S endless_f64_t
#define ENDLESS_A endless_acc_f64_t
#define ENDLESS_L endless_fac_f64_t
#include ENDLESS_TEMPLATE
#undef ENDLESS_SFX
#undef ENDLESS_S
#undef ENDLESS_A
#undef ENDLESS_L

#define ENDLESS_SFX _f32
#define ENDLESS_S endless_f32_t
#define ENDLESS_A endless_acc_f32_t
#define ENDLESS_L endless_fac_f32_t
#include ENDLESS_TEMPLATE
#undef ENDLESS_SFX
#undef ENDLESS_S
#undef ENDLESS_A
#undef ENDLESS_L

#define ENDLESS_SFX _q16
#define ENDLESS_S endless_q16_t
#define ENDLESS_A endless_acc_q16_t
#define ENDLESS_L endless_fac_q16_t
#include ENDLESS_TEMPLATE
#undef ENDLESS_SFX
#undef ENDLESS_S
#undef ENDLESS_A
#undef ENDLESS_L

#undef ENDLESS_TEMPLATE
