/* Inverse kinematics and structure matrix (eq. 1 and 3 of Pott & Miermeister).
 *
 * For cable i: l_i = a_i - r - R b_i (vector from platform anchor to base anchor, world
 * frame), length |l_i|, unit vector u_i = l_i / |l_i|, and column i of the structure
 * matrix A^T (6 x m): [u_i ; (R b_i) x u_i]. Cable forces f >= 0 pull the platform along
 * u_i; the platform is in equilibrium when A^T f + w = 0 for the applied wrench w
 * (force [N], torque about the platform origin [N m], world frame).
 *
 * The model is read-only; endless_data_*_t is the caller-owned, preallocated workspace
 * (one per thread) that holds every per-pose result and the scratch of the force
 * distribution. In the q16 build positions are Q16.16 metres and unit vectors Q16.16. */
#ifndef ENDLESS_KINEMATICS_H
#define ENDLESS_KINEMATICS_H

#include <stdint.h>

#include "endless/config.h"
#include "endless/linalg.h"
#include "endless/model.h"
#include "endless/scalar.h"
#include "endless/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ENDLESS_TEMPLATE "endless/detail/kinematics_t.h"
#include "endless/detail/instantiate.h"

#ifdef __cplusplus
}
#endif

#endif
