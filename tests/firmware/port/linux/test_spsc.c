/* SPSC ring of the LCM publisher (firmware/port/linux/spsc.h): order, full ring drops and
 * counts, wrap-around, and a two-thread run where every element arrives once and in order. */
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "spsc.h"

static void test_init_checks(void **state)
{
    (void)state;
    endless_spsc_t r;
    uint32_t buf[8];
    assert_int_equal(endless_spsc_init(&r, buf, 8, sizeof buf[0]), ENDLESS_OK);
    assert_int_equal(endless_spsc_init(&r, buf, 6, sizeof buf[0]), ENDLESS_E_ARG);
    assert_int_equal(endless_spsc_init(&r, buf, 1, sizeof buf[0]), ENDLESS_E_ARG);
    assert_int_equal(endless_spsc_init(&r, buf, 8, 0), ENDLESS_E_ARG);
    assert_int_equal(endless_spsc_init(&r, NULL, 8, 4), ENDLESS_E_ARG);
    assert_int_equal(endless_spsc_init(NULL, buf, 8, 4), ENDLESS_E_ARG);
}

static void test_fifo_full_wrap(void **state)
{
    (void)state;
    endless_spsc_t r;
    uint32_t buf[4];
    endless_spsc_init(&r, buf, 4, sizeof buf[0]);
    uint32_t v = 0, out = 0;
    assert_int_equal(endless_spsc_pop(&r, &out), 0);
    for (v = 1; v <= 4; ++v) {
        assert_int_equal(endless_spsc_push(&r, &v), 1);
    }
    v = 99;
    assert_int_equal(endless_spsc_push(&r, &v), 0); /* full: dropped, counted */
    assert_int_equal(atomic_load(&r.dropped), 1);
    assert_int_equal(endless_spsc_count(&r), 4);
    assert_int_equal(atomic_load(&r.high_water), 4);
    for (uint32_t want = 1; want <= 4; ++want) {
        assert_int_equal(endless_spsc_pop(&r, &out), 1);
        assert_int_equal(out, want);
    }
    assert_int_equal(endless_spsc_pop(&r, &out), 0);
    /* many wraps of the slot index */
    for (uint32_t k = 0; k < 1000; ++k) {
        v = k;
        assert_int_equal(endless_spsc_push(&r, &v), 1);
        v = k + 100000;
        assert_int_equal(endless_spsc_push(&r, &v), 1);
        assert_int_equal(endless_spsc_pop(&r, &out), 1);
        assert_int_equal(out, k);
        assert_int_equal(endless_spsc_pop(&r, &out), 1);
        assert_int_equal(out, k + 100000);
    }
    assert_int_equal(atomic_load(&r.dropped), 1);
}

#define N_ELEMS 200000u

typedef struct {
    uint64_t seq;
    uint64_t check; /* seq * constant: a torn copy would not match */
} elem_t;

static void *consumer(void *arg)
{
    endless_spsc_t *r = arg;
    static uint64_t result[2]; /* [0] received, [1] errors */
    uint64_t last = 0, got = 0, errors = 0;
    elem_t e;
    while (got + atomic_load(&r->dropped) < N_ELEMS) {
        if (endless_spsc_pop(r, &e)) {
            if (e.check != e.seq * 0x9E3779B97F4A7C15ull || (got > 0 && e.seq <= last)) {
                ++errors;
            }
            last = e.seq;
            ++got;
        }
    }
    while (endless_spsc_pop(r, &e)) {
        ++got;
    }
    result[0] = got;
    result[1] = errors;
    return result;
}

static void test_two_threads(void **state)
{
    (void)state;
    endless_spsc_t r;
    static elem_t buf[64];
    endless_spsc_init(&r, buf, 64, sizeof buf[0]);
    pthread_t t;
    assert_int_equal(pthread_create(&t, NULL, consumer, &r), 0);
    uint64_t stored = 0;
    for (uint64_t s = 1; s <= N_ELEMS; ++s) {
        elem_t e = {s, s * 0x9E3779B97F4A7C15ull};
        stored += (uint64_t)endless_spsc_push(&r, &e);
    }
    void *res = NULL;
    pthread_join(t, &res);
    const uint64_t *result = res;
    assert_int_equal(result[1], 0);      /* in order, never torn */
    assert_int_equal(result[0], stored); /* every stored element arrived once */
    assert_int_equal(stored + atomic_load(&r.dropped), N_ELEMS); /* the rest was counted */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_init_checks),
        cmocka_unit_test(test_fifo_full_wrap),
        cmocka_unit_test(test_two_threads),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
