/* Name mangling for the one-source, three-format core (internal).
 *
 * Headers under detail/ *_t.h are templates: they are included once per number format with
 * ENDLESS_SFX (symbol suffix) and ENDLESS_S (scalar type) and ENDLESS_A (accumulator type)
 * defined by detail/instantiate.h. ENDLESS_N(ik) expands to endless_ik_f64 and so on.
 * These are the only function-like macros of the core: token pasting cannot be done by an
 * inline function (STYLE rule 11 deviation, listed in docs/misra.md). */
#ifndef ENDLESS_DETAIL_TMPL_H
#define ENDLESS_DETAIL_TMPL_H

#define ENDLESS_CAT3_(a, b, c) a##b##c
#define ENDLESS_CAT3(a, b, c) ENDLESS_CAT3_(a, b, c)
#define ENDLESS_CAT4_(a, b, c, d) a##b##c##d
#define ENDLESS_CAT4(a, b, c, d) ENDLESS_CAT4_(a, b, c, d)

/* function name: endless_<name><sfx> */
#define ENDLESS_N(name) ENDLESS_CAT3(endless_, name, ENDLESS_SFX)
/* type name: endless_<name><sfx>_t */
#define ENDLESS_T(name) ENDLESS_CAT4(endless_, name, ENDLESS_SFX, _t)

#endif
