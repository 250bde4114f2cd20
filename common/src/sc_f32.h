/* Private: float format of sc.h. */
#include <stdint.h>

#define ENDLESS_SFX _f32
#define ENDLESS_S endless_f32_t
#define ENDLESS_A endless_acc_f32_t

typedef float sc_t;
typedef float acc_t;
#define SC_FP_BITS_T uint32_t
#define SC_FP_BIAS 127
#define SC_FP_MANT_BITS 23

#define SC_FP_SQRT sqrtf
#define SC_FP_SIN sinf
#define SC_FP_COS cosf
#define SC_FP_ATAN2 atan2f
#define SC_FP_FABS fabsf

#include "sc_fp.h"
