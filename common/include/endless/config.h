/* Compile-time limits of the portable core. */
#ifndef ENDLESS_CONFIG_H
#define ENDLESS_CONFIG_H

/* Maximum number of cables a model may have. The clamped-cable bit mask of the force
 * distribution is 32 bits wide, so the limit is 32. Override with -DENDLESS_MAX_CABLES=N. */
#ifndef ENDLESS_MAX_CABLES
#define ENDLESS_MAX_CABLES 16
#endif

/* Degrees of freedom of the platform: force distributions need at least DOF + 1 cables. */
#define ENDLESS_DOF 6
#define ENDLESS_MIN_CABLES (ENDLESS_DOF + 1)

#if ENDLESS_MAX_CABLES < ENDLESS_MIN_CABLES || ENDLESS_MAX_CABLES > 32
#error "ENDLESS_MAX_CABLES must be in [7, 32]"
#endif

#endif
