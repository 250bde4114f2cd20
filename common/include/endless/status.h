/* Status codes shared by every module of endless. */
#ifndef ENDLESS_STATUS_H
#define ENDLESS_STATUS_H

#ifdef __cplusplus
extern "C" {
#endif

/* Every function that can fail returns one of these; 0 is success, failures are negative. */
typedef enum {
    ENDLESS_OK = 0,
    ENDLESS_E_ARG = -1,       /* NULL pointer or a size out of its allowed range */
    ENDLESS_E_RANGE = -2,     /* a value outside its documented range */
    ENDLESS_E_NONFINITE = -3, /* NaN or infinity in an input or a result */
    ENDLESS_E_SINGULAR = -4,  /* rank loss: zero-length cable, singular or ill-conditioned matrix */
    ENDLESS_E_INFEASIBLE = -5, /* no force distribution within the bounds was found */
    ENDLESS_E_OVERFLOW = -6,   /* fixed-point overflow (the result saturated) */
    ENDLESS_E_CRC = -7,
    ENDLESS_E_VERSION = -8,
    ENDLESS_E_TIMEOUT = -9,
    ENDLESS_E_BUS = -10,
    ENDLESS_E_STATE = -11,
    ENDLESS_E_NOSYS = -12 /* an optional operation that is not provided */
} endless_status_t;

/* A human sentence for a status code; never NULL, valid for the program's lifetime.
 * Unknown codes give "unknown status". Callable anywhere (control loop included). */
const char *endless_status_str(endless_status_t status);

#ifdef __cplusplus
}
#endif

#endif
