/* Private: double format of sc.h. */
#include <stdint.h>

#define ENDLESS_SFX _f64
#define ENDLESS_S endless_f64_t
#define ENDLESS_A endless_acc_f64_t

typedef double sc_t;
typedef double acc_t;
#define SC_FP_BITS_T uint64_t
#define SC_FP_BIAS 1023
#define SC_FP_MANT_BITS 52

#define SC_FP_SQRT sqrt
#define SC_FP_SIN sin
#define SC_FP_COS cos
#define SC_FP_ATAN2 atan2
#define SC_FP_FABS fabs

#include "sc_fp.h"
