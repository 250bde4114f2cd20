/* Transmit queue of endless-fw (firmware/port/linux/txq.h) over a mocked socket: a full queue
 * (ENOBUFS) keeps the unsent frames for the next cycle, the next cycle's RPDOs and SYNC
 * supersede the stale ones, NMT/SDO frames are never dropped by the rule, other send errors
 * drop the frame, overflow is counted. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "txq.h"

/* The mock socket: accepts `budget` frames, then refuses with ENOBUFS (again = 1), or fails
 * hard for ids listed in fail_id; records what it accepted. */
typedef struct {
    int budget;
    canid_t fail_id;
    canid_t sent[256];
    uint8_t sent_fd[256];
    uint8_t sent_b0[256];
    size_t n_sent;
    size_t calls;
} mock_t;

static endless_status_t mock_send(void *ctx, const struct canfd_frame *f, int fd, int *again)
{
    mock_t *m = ctx;
    ++m->calls;
    *again = 0;
    if (m->fail_id != 0 && f->can_id == m->fail_id) {
        return ENDLESS_E_BUS;
    }
    if (m->budget <= 0) {
        *again = 1;
        return ENDLESS_E_BUS;
    }
    --m->budget;
    m->sent_fd[m->n_sent] = (uint8_t)fd;
    m->sent_b0[m->n_sent] = f->data[0];
    m->sent[m->n_sent++] = f->can_id;
    return ENDLESS_OK;
}

static endless_txq_item_t item(canid_t id, uint8_t b0)
{
    endless_txq_item_t it;
    memset(&it, 0, sizeof it);
    it.frame.can_id = id;
    it.frame.len = 8;
    it.frame.data[0] = b0;
    return it;
}

/* One cycle of 4 drives: RPDO 0x201..0x204 then SYNC, data[0] = cycle number. */
static size_t cycle_frames(endless_txq_item_t *out, uint8_t cycle)
{
    for (canid_t n = 1; n <= 4; ++n) {
        out[n - 1] = item(0x200u + n, cycle);
    }
    out[4] = item(0x080u, cycle);
    out[4].frame.len = 0;
    return 5;
}

static void test_cyclic_ids(void **state)
{
    (void)state;
    assert_true(endless_txq_is_cyclic(0x080u));
    assert_true(endless_txq_is_cyclic(0x201u));
    assert_true(endless_txq_is_cyclic(0x27Fu));
    assert_false(endless_txq_is_cyclic(0x200u));
    assert_false(endless_txq_is_cyclic(0x000u)); /* NMT */
    assert_false(endless_txq_is_cyclic(0x601u)); /* SDO */
    assert_false(endless_txq_is_cyclic(0x081u)); /* EMCY id: not sent by the master, not cyclic */
    assert_false(endless_txq_is_cyclic(0x201u | CAN_EFF_FLAG));
}

static void test_all_sent(void **state)
{
    (void)state;
    endless_txq_t q;
    assert_int_equal(endless_txq_init(&q), ENDLESS_OK);
    mock_t m = {.budget = 100};
    endless_txq_item_t f[8];
    size_t n = cycle_frames(f, 1);
    f[2].fd = 1;
    assert_int_equal(endless_txq_push(&q, f, n), ENDLESS_OK);
    size_t sent = 0;
    assert_int_equal(endless_txq_flush(&q, mock_send, &m, &sent), ENDLESS_OK);
    assert_int_equal(sent, 5);
    assert_int_equal(q.n, 0);
    const canid_t want[] = {0x201, 0x202, 0x203, 0x204, 0x080};
    for (size_t i = 0; i < 5; ++i) {
        assert_int_equal(m.sent[i], want[i]);
        assert_int_equal(m.sent_fd[i], i == 2 ? 1 : 0);
    }
}

static void test_enobufs_retry_and_supersede(void **state)
{
    (void)state;
    endless_txq_t q;
    endless_txq_init(&q);
    mock_t m = {.budget = 2};
    endless_txq_item_t f[8];
    /* cycle 1: an NMT and an SDO frame ahead of the cyclic ones; the socket takes two */
    endless_txq_item_t c1[8];
    c1[0] = item(0x000u, 0x01);
    c1[1] = item(0x601u, 0x2B);
    size_t n = 2 + cycle_frames(c1 + 2, 1);
    assert_int_equal(endless_txq_push(&q, c1, n), ENDLESS_OK);
    size_t sent = 0;
    assert_int_equal(endless_txq_flush(&q, mock_send, &m, &sent), ENDLESS_E_BUS);
    assert_int_equal(sent, 2);
    assert_int_equal(q.n, 5);     /* RPDO 1-4 and SYNC of cycle 1 wait */
    assert_int_equal(m.calls, 3); /* stopped at the first refusal: no busy retry */

    /* cycle 2: its RPDOs and SYNC replace the stale ones; nothing of cycle 1 is sent */
    m.budget = 100;
    n = cycle_frames(f, 2);
    assert_int_equal(endless_txq_push(&q, f, n), ENDLESS_OK);
    assert_int_equal(q.superseded, 5);
    assert_int_equal(endless_txq_flush(&q, mock_send, &m, &sent), ENDLESS_OK);
    assert_int_equal(sent, 5);
    for (size_t i = 2; i < m.n_sent; ++i) {
        assert_int_equal(m.sent_b0[i], 2);
    }
    assert_int_equal(m.sent[m.n_sent - 1], 0x080u); /* SYNC last: RPDOs before SYNC */
}

static void test_nmt_sdo_kept_in_order(void **state)
{
    (void)state;
    endless_txq_t q;
    endless_txq_init(&q);
    mock_t m = {.budget = 0};
    endless_txq_item_t c1[3] = {item(0x000u, 0x01), item(0x601u, 0x2F), item(0x602u, 0x2F)};
    endless_txq_push(&q, c1, 3);
    assert_int_equal(endless_txq_flush(&q, mock_send, &m, NULL), ENDLESS_E_BUS);
    assert_int_equal(q.n, 3);
    /* next cycle also sends an SDO to node 1 (same id): the old one is not superseded */
    endless_txq_item_t c2[2] = {item(0x601u, 0x40), item(0x080u, 0)};
    endless_txq_push(&q, c2, 2);
    assert_int_equal(q.n, 5);
    assert_int_equal(q.superseded, 0);
    assert_int_equal(q.retried, 3);
    m.budget = 100;
    assert_int_equal(endless_txq_flush(&q, mock_send, &m, NULL), ENDLESS_OK);
    const canid_t want[] = {0x000, 0x601, 0x602, 0x601, 0x080};
    const uint8_t want_b0[] = {0x01, 0x2F, 0x2F, 0x40, 0};
    assert_int_equal(m.n_sent, 5);
    for (size_t i = 0; i < 5; ++i) {
        assert_int_equal(m.sent[i], want[i]);
        assert_int_equal(m.sent_b0[i], want_b0[i]);
    }
}

static void test_hard_error_drops_one(void **state)
{
    (void)state;
    endless_txq_t q;
    endless_txq_init(&q);
    mock_t m = {.budget = 100, .fail_id = 0x202u};
    endless_txq_item_t f[8];
    size_t n = cycle_frames(f, 1);
    endless_txq_push(&q, f, n);
    size_t sent = 0;
    assert_int_equal(endless_txq_flush(&q, mock_send, &m, &sent), ENDLESS_E_BUS);
    assert_int_equal(sent, 4);
    assert_int_equal(q.n, 0);
    assert_int_equal(q.failed, 1);
}

static void test_overflow(void **state)
{
    (void)state;
    endless_txq_t q;
    endless_txq_init(&q);
    endless_txq_item_t f[ENDLESS_TXQ_CAP + 10];
    for (size_t i = 0; i < ENDLESS_TXQ_CAP + 10; ++i) {
        f[i] = item(0x601u, (uint8_t)i); /* SDO frames are never superseded */
    }
    assert_int_equal(endless_txq_push(&q, f, ENDLESS_TXQ_CAP + 10), ENDLESS_E_RANGE);
    assert_int_equal(q.n, ENDLESS_TXQ_CAP);
    assert_int_equal(q.overflow, 10);
    assert_int_equal(endless_txq_push(&q, f, 1), ENDLESS_E_RANGE);
    assert_int_equal(q.overflow, 11);
    assert_int_equal(endless_txq_push(NULL, f, 1), ENDLESS_E_ARG);
    assert_int_equal(endless_txq_push(&q, NULL, 1), ENDLESS_E_ARG);
    assert_int_equal(endless_txq_flush(&q, NULL, NULL, NULL), ENDLESS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cyclic_ids),
        cmocka_unit_test(test_all_sent),
        cmocka_unit_test(test_enobufs_retry_and_supersede),
        cmocka_unit_test(test_nmt_sdo_kept_in_order),
        cmocka_unit_test(test_hard_error_drops_one),
        cmocka_unit_test(test_overflow),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
