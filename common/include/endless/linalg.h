/* Small fixed-size linear algebra: rotations and a 6x6 Cholesky solve with a rank check.
 *
 * Conventions: 3x3 matrices are row-major arrays of 9; R = Rz(yaw) Ry(pitch) Rx(roll)
 * (roll about x first, then pitch about y, then yaw about z, all about fixed axes); unit
 * quaternions are (w, x, y, z). Angles in radians. In the q16 build every input and output
 * is Q16.16; the Gram matrix of the Cholesky solve is given in the accumulator format. */
#ifndef ENDLESS_LINALG_H
#define ENDLESS_LINALG_H

#include <stdint.h>

#include "endless/config.h"
#include "endless/scalar.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ENDLESS_TEMPLATE "endless/detail/linalg_t.h"
#include "endless/detail/instantiate.h"

#ifdef __cplusplus
}
#endif

#endif
