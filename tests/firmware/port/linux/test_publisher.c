/* The LCM publisher thread of endless-fw (firmware/port/linux/publisher.h) over LCM's memq://
 * provider (in-process, no network), or the URL in ENDLESS_TEST_LCM_URL (CTest runs it once
 * more with UDP multicast inside a private network namespace, tests/support/netns-run):
 * every queued telemetry message and event arrives on its channel, in order and with its
 * content; the channel prefix is configurable; stats count. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "publisher.h"

#define N_TEL 40
#define N_EV 10

typedef struct {
    int n_tel;
    int n_ev;
    int64_t tel_cycle[N_TEL];
    float tel_force3[N_TEL];
    int64_t ev_cycle[N_EV];
    char ev_text[N_EV][ENDLESS_PUB_TEXT_LEN];
    int16_t ev_code[N_EV];
    char tel_channel[64];
    char ev_channel[64];
} received_t;

static void on_tel(const lcm_recv_buf_t *rbuf, const char *channel, const endless_telemetry_t *msg,
                   void *user)
{
    (void)rbuf;
    received_t *r = user;
    if (r->n_tel < N_TEL) {
        r->tel_cycle[r->n_tel] = msg->cycle;
        r->tel_force3[r->n_tel] = msg->force_n[3];
    }
    ++r->n_tel;
    snprintf(r->tel_channel, sizeof r->tel_channel, "%s", channel);
}

static void on_ev(const lcm_recv_buf_t *rbuf, const char *channel, const endless_event_t *msg,
                  void *user)
{
    (void)rbuf;
    received_t *r = user;
    if (r->n_ev < N_EV) {
        r->ev_cycle[r->n_ev] = msg->cycle;
        r->ev_code[r->n_ev] = msg->code;
        snprintf(r->ev_text[r->n_ev], ENDLESS_PUB_TEXT_LEN, "%s", msg->text);
    }
    ++r->n_ev;
    snprintf(r->ev_channel, sizeof r->ev_channel, "%s", channel);
}

static endless_pub_t pub; /* large: not on the stack */

static const char *url(void)
{
    const char *u = getenv("ENDLESS_TEST_LCM_URL");
    return (u != NULL && *u != '\0') ? u : "memq://";
}

static void run(const char *prefix, const char *ch_tel, const char *ch_ev)
{
    lcm_t *lcm = lcm_create(url());
    assert_non_null(lcm);
    received_t r;
    memset(&r, 0, sizeof r);
    endless_telemetry_t_subscription_t *st = endless_telemetry_t_subscribe(lcm, ch_tel, on_tel, &r);
    endless_event_t_subscription_t *se = endless_event_t_subscribe(lcm, ch_ev, on_ev, &r);
    assert_non_null(st);
    assert_non_null(se);
    assert_int_equal(endless_pub_start(&pub, lcm, prefix, 0), ENDLESS_OK);

    int queued_tel = 0, queued_ev = 0;
    for (int i = 0; i < N_TEL; ++i) {
        endless_telemetry_t m;
        memset(&m, 0, sizeof m);
        m.cycle = 10 * i;
        m.n_cables = 12;
        m.force_n[3] = 1.5f * (float)i;
        queued_tel += endless_pub_telemetry(&pub, &m);
        /* paced like the loop: each message is handled before the next (a burst of UDP
         * datagrams could overflow LCM's receive side, which is not what is tested here) */
        for (int k = 0; k < 200 && r.n_tel < i + 1; ++k) {
            (void)lcm_handle_timeout(lcm, 5);
        }
        if (i % 4 == 0) {
            endless_pub_event_t e;
            memset(&e, 0, sizeof e);
            e.cycle = 10 * i;
            e.code = (int16_t)(100 + i / 4);
            e.cable = e.bus = e.node = -1;
            snprintf(e.text, sizeof e.text, "event %d", i / 4);
            queued_ev += endless_pub_event(&pub, &e);
        }
    }
    /* the rings hold 64 and 256: nothing may have been dropped here */
    assert_int_equal(queued_tel, N_TEL);
    assert_int_equal(queued_ev, N_EV);
    endless_pub_stop(&pub); /* publishes what is queued, joins */
    endless_pub_stop(&pub); /* idempotent */
    assert_int_equal(endless_pub_telemetry(&pub, &(endless_telemetry_t){0}),
                     0); /* not running: dropped */

    for (int k = 0; k < 1000 && (r.n_tel < N_TEL || r.n_ev < N_EV); ++k) {
        (void)lcm_handle_timeout(lcm, 10);
    }
    assert_int_equal(r.n_tel, N_TEL);
    assert_int_equal(r.n_ev, N_EV);
    assert_string_equal(r.tel_channel, ch_tel);
    assert_string_equal(r.ev_channel, ch_ev);
    for (int i = 0; i < N_TEL; ++i) {
        assert_true(r.tel_cycle[i] == 10 * i);
        assert_true(r.tel_force3[i] == 1.5f * (float)i);
    }
    for (int i = 0; i < N_EV; ++i) {
        assert_true(r.ev_cycle[i] == 40 * i);
        assert_int_equal(r.ev_code[i], 100 + i);
        char want[32];
        snprintf(want, sizeof want, "event %d", i);
        assert_string_equal(r.ev_text[i], want);
    }
    endless_pub_stats_t s;
    endless_pub_stats(&pub, &s);
    assert_int_equal(s.telemetry_published, N_TEL);
    assert_int_equal(s.events_published, N_EV);
    assert_int_equal(s.telemetry_dropped, 0);
    assert_int_equal(s.events_dropped, 0);
    assert_int_equal(s.publish_errors, 0);
    assert_true(s.publish_max_ns > 0);
    assert_true(s.telemetry_high_water >= 1 &&
                s.telemetry_high_water <= ENDLESS_PUB_TELEMETRY_SLOTS);

    endless_telemetry_t_unsubscribe(lcm, st);
    endless_event_t_unsubscribe(lcm, se);
    lcm_destroy(lcm);
}

static void test_default_channels(void **state)
{
    (void)state;
    run(NULL, "ENDLESS_TELEMETRY", "ENDLESS_EVENT");
}

static void test_prefix(void **state)
{
    (void)state;
    run("Z12_A", "Z12_A_TELEMETRY", "Z12_A_EVENT");
}

static void test_refusals(void **state)
{
    (void)state;
    lcm_t *lcm = lcm_create(url());
    assert_non_null(lcm);
    assert_int_equal(endless_pub_start(&pub, NULL, NULL, 0), ENDLESS_E_ARG);
    assert_int_equal(endless_pub_start(NULL, lcm, NULL, 0), ENDLESS_E_ARG);
    assert_int_equal(endless_pub_start(&pub, lcm, "bad prefix", 0), ENDLESS_E_ARG);
    assert_int_equal(endless_pub_start(&pub, lcm, "", 0), ENDLESS_E_ARG);
    assert_int_equal(endless_pub_start(&pub, lcm, NULL, 2000000u), ENDLESS_E_ARG);
    lcm_destroy(lcm);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_channels),
        cmocka_unit_test(test_prefix),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
