/* The loop-back CiA 402 drives of the emulated board run (firmware/port/mcu/loopback.h):
 * the routing around the reference drive (endless/protocol/drive.h, tested on its own in
 * tests/firmware/protocol/test_drive.c) in its ideal configuration: boot-up heartbeats, NMT, SDO
 * confirmations and aborts, the CiA 402 enable sequence in CSP with position actual = target, TPDO1
 * only on SYNC of the drive's bus and only when operational, heartbeats at the 0x1017 period, reset
 * communication, dropped answers, argument refusals. Two buses: drives (bus 0, node 1), (bus 0,
 * node 2), (bus 1, node 1). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "loopback.h"

static endless_fw_t g_fw;
static endless_mcu_loopback_t g_lb;
static endless_fw_frame_t g_rx[64];

static void setup_drives(void)
{
    memset(&g_fw, 0, sizeof g_fw);
    g_fw.m = 3;
    g_fw.drives.drive[0].bus = 0;
    g_fw.drives.drive[0].node = 1;
    g_fw.drives.drive[1].bus = 0;
    g_fw.drives.drive[1].node = 2;
    g_fw.drives.drive[2].bus = 1;
    g_fw.drives.drive[2].node = 1;
    g_fw.drives.drive[2].fd = 1;
    const int32_t pos[3] = {1000, 2000, 3000};
    assert_int_equal(endless_mcu_loopback_init(&g_lb, &g_fw, pos), ENDLESS_OK);
}

static uint32_t step(uint64_t now_us, const endless_fw_frame_t *tx, uint32_t n_tx)
{
    uint32_t n = 99;
    assert_int_equal(endless_mcu_loopback_step(&g_lb, now_us, tx, n_tx, g_rx, 64, &n), ENDLESS_OK);
    return n;
}

static endless_fw_frame_t nmt(uint8_t bus, uint8_t cmd, uint8_t node)
{
    endless_fw_frame_t f = {bus, {0}, 0};
    assert_int_equal(endless_canopen_encode_nmt(cmd, node, &f.frame), ENDLESS_OK);
    return f;
}

static endless_fw_frame_t sync_on(uint8_t bus)
{
    endless_fw_frame_t f = {bus, {0}, 0};
    assert_int_equal(endless_canopen_encode_sync(0, &f.frame), ENDLESS_OK);
    return f;
}

static endless_fw_frame_t rpdo(uint8_t bus, uint8_t node, uint16_t cw, int32_t target,
                               int16_t torque)
{
    endless_fw_frame_t f = {bus, {0}, 0};
    endless_canopen_rpdo1_t v = {cw, target, torque};
    assert_int_equal(endless_canopen_encode_rpdo1(node, &v, 0, &f.frame), ENDLESS_OK);
    return f;
}

static endless_fw_frame_t sdo_write(uint8_t bus, uint8_t node, uint16_t index, uint8_t sub,
                                    uint8_t size, uint32_t value)
{
    endless_fw_frame_t f = {bus, {0}, 0};
    endless_sdo_t s = {ENDLESS_SDO_DOWNLOAD_REQ, index, sub, size, value};
    assert_int_equal(endless_canopen_encode_sdo(node, 1, &s, &f.frame), ENDLESS_OK);
    return f;
}

/* endless's PDO1 layout into the three drives, as the firmware's start-up writes it (their
 * factory mapping differs) */
static void map_pdos(uint64_t t_us)
{
    for (int tx = 0; tx < 2; ++tx) {
        for (uint8_t k = 0; k < ENDLESS_CANOPEN_PDO1_CONFIG_STEPS; ++k) {
            endless_fw_frame_t f[3];
            for (int i = 0; i < 3; ++i) {
                const uint8_t bus = g_fw.drives.drive[i].bus, node = g_fw.drives.drive[i].node;
                endless_sdo_t w;
                assert_int_equal(endless_canopen_pdo1_config(node, tx, 1, k, &w), ENDLESS_OK);
                f[i] = sdo_write(bus, node, w.index, w.subindex, w.size, w.value);
            }
            (void)step(t_us, f, 3);
        }
    }
}

/* the heartbeat state of (bus, node) among the answers, or -1 */
static int heartbeat_of(uint32_t n, uint8_t bus, uint8_t node)
{
    for (uint32_t i = 0; i < n; ++i) {
        uint8_t nd = 0, st = 0;
        if (g_rx[i].bus == bus &&
            endless_canopen_decode_heartbeat(&g_rx[i].frame, &nd, &st) == ENDLESS_OK &&
            nd == node) {
            return st;
        }
    }
    return -1;
}

/* the TPDO1 of (bus, node) among the answers; 0 when there is none */
static int tpdo_of(uint32_t n, uint8_t bus, uint8_t node, endless_canopen_tpdo1_t *t)
{
    for (uint32_t i = 0; i < n; ++i) {
        uint8_t nd = 0;
        if (g_rx[i].bus == bus &&
            endless_canopen_decode_tpdo1(&g_rx[i].frame, &nd, t) == ENDLESS_OK && nd == node) {
            return 1;
        }
    }
    return 0;
}

static void test_boot_and_nmt(void **state)
{
    (void)state;
    setup_drives();
    uint32_t n = step(0, NULL, 0);
    assert_int_equal(n, 3);
    assert_int_equal(heartbeat_of(n, 0, 1), ENDLESS_CANOPEN_HB_BOOTUP);
    assert_int_equal(heartbeat_of(n, 0, 2), ENDLESS_CANOPEN_HB_BOOTUP);
    assert_int_equal(heartbeat_of(n, 1, 1), ENDLESS_CANOPEN_HB_BOOTUP);
    assert_int_equal(step(1000, NULL, 0), 0); /* once only; no heartbeat period yet */

    /* not operational: RPDO ignored, SYNC unanswered */
    endless_fw_frame_t tx[2] = {rpdo(0, 1, ENDLESS_CIA402_CW_SHUTDOWN, 0, 0), sync_on(0)};
    assert_int_equal(step(2000, tx, 2), 0);
    assert_int_equal(g_lb.drive[0].drv.cia, ENDLESS_CIA402_SWITCH_ON_DISABLED);

    /* start on bus 0, all nodes: bus 1's drive stays pre-operational */
    tx[0] = nmt(0, ENDLESS_CANOPEN_NMT_START, 0);
    assert_int_equal(step(3000, tx, 1), 0);
    assert_int_equal(g_lb.drive[0].drv.nmt, ENDLESS_CANOPEN_HB_OPERATIONAL);
    assert_int_equal(g_lb.drive[1].drv.nmt, ENDLESS_CANOPEN_HB_OPERATIONAL);
    assert_int_equal(g_lb.drive[2].drv.nmt, ENDLESS_CANOPEN_HB_PREOP);
    /* stop node 2 only */
    tx[0] = nmt(0, ENDLESS_CANOPEN_NMT_STOP, 2);
    assert_int_equal(step(4000, tx, 1), 0);
    assert_int_equal(g_lb.drive[0].drv.nmt, ENDLESS_CANOPEN_HB_OPERATIONAL);
    assert_int_equal(g_lb.drive[1].drv.nmt, ENDLESS_CANOPEN_HB_STOPPED);
    /* reset communication: boot-up again, heartbeat period forgotten */
    g_lb.drive[0].drv.heartbeat_ms = 50;
    g_lb.drive[0].drv.next_heartbeat_us = 1000000; /* not due in this test */
    tx[0] = nmt(0, ENDLESS_CANOPEN_NMT_RESET_COMM, 1);
    n = step(5000, tx, 1);
    assert_int_equal(n, 1);
    assert_int_equal(heartbeat_of(n, 0, 1), ENDLESS_CANOPEN_HB_BOOTUP);
    assert_int_equal(g_lb.drive[0].drv.nmt, ENDLESS_CANOPEN_HB_PREOP);
    assert_int_equal(g_lb.drive[0].drv.heartbeat_ms, 0);
}

static void test_sdo(void **state)
{
    (void)state;
    setup_drives();
    (void)step(0, NULL, 0);
    endless_fw_frame_t tx[2] = {sdo_write(0, 2, ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER, 0, 2, 50),
                                sdo_write(1, 1, ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD, 1, 1, 2)};
    uint32_t n = step(1000, tx, 2);
    assert_int_equal(n, 2);
    for (uint32_t i = 0; i < 2; ++i) {
        uint8_t node = 0, to_drive = 1;
        endless_sdo_t r;
        assert_int_equal(endless_canopen_decode_sdo(&g_rx[i].frame, &node, &to_drive, &r),
                         ENDLESS_OK);
        assert_int_equal(to_drive, 0);
        assert_int_equal(r.cmd, ENDLESS_SDO_DOWNLOAD_RSP);
        assert_int_equal(g_rx[i].bus, i == 0 ? 0 : 1);
        assert_int_equal(r.index, i == 0 ? ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER
                                         : ENDLESS_CANOPEN_OD_INTERPOLATION_PERIOD);
        assert_int_equal(r.subindex, i == 0 ? 0 : 1);
    }
    assert_int_equal(g_lb.drive[1].drv.heartbeat_ms, 50);
    assert_int_equal(g_lb.drive[2].drv.heartbeat_ms, 0);

    /* heartbeats of node 2 every 50 ms with its NMT state, not before */
    assert_int_equal(heartbeat_of(step(40000, NULL, 0), 0, 2), -1);
    n = step(51000, NULL, 0);
    assert_int_equal(heartbeat_of(n, 0, 2), ENDLESS_CANOPEN_HB_PREOP);
    assert_int_equal(heartbeat_of(step(60000, NULL, 0), 0, 2), -1);
    assert_int_equal(heartbeat_of(step(101000, NULL, 0), 0, 2), ENDLESS_CANOPEN_HB_PREOP);

    /* a read of an object the drive does not have is aborted; a request for an unknown
     * node is ignored */
    endless_fw_frame_t up = {0, {0}, 0};
    endless_sdo_t q = {ENDLESS_SDO_UPLOAD_REQ, 0x2000, 0, 0, 0};
    assert_int_equal(endless_canopen_encode_sdo(1, 1, &q, &up.frame), ENDLESS_OK);
    tx[0] = up;
    tx[1] = sdo_write(0, 9, ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 1, 8);
    n = step(102000, tx, 2);
    assert_int_equal(n, 1);
    uint8_t node = 0;
    endless_sdo_t r;
    assert_int_equal(endless_canopen_decode_sdo(&g_rx[0].frame, &node, NULL, &r), ENDLESS_OK);
    assert_int_equal(node, 1);
    assert_int_equal(r.cmd, ENDLESS_SDO_ABORT);
    assert_int_equal(r.value, ENDLESS_CANOPEN_SDO_ABORT_NO_OBJECT);
}

static void test_enable_and_follow(void **state)
{
    (void)state;
    setup_drives();
    (void)step(0, NULL, 0);
    endless_fw_frame_t tx[4] = {
        nmt(0, ENDLESS_CANOPEN_NMT_START, 0), nmt(1, ENDLESS_CANOPEN_NMT_START, 0),
        sdo_write(0, 1, ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 1, ENDLESS_CANOPEN_MODE_CSP)};
    (void)step(1000, tx, 3);
    map_pdos(1001);
    const uint16_t seq[3] = {ENDLESS_CIA402_CW_SHUTDOWN, ENDLESS_CIA402_CW_SWITCH_ON,
                             ENDLESS_CIA402_CW_ENABLE_OPERATION};
    const endless_cia402_state_t want[3] = {ENDLESS_CIA402_READY_TO_SWITCH_ON,
                                            ENDLESS_CIA402_SWITCHED_ON,
                                            ENDLESS_CIA402_OPERATION_ENABLED};
    for (int k = 0; k < 3; ++k) {
        /* node 1 of bus 0 steps through the sequence with a target it must ignore until enabled */
        tx[0] = rpdo(0, 1, seq[k], 5555, 100);
        tx[1] = sync_on(0);
        uint32_t n = step(2000 + 1000u * (uint64_t)k, tx, 2);
        endless_canopen_tpdo1_t t;
        assert_true(tpdo_of(n, 0, 1, &t));
        assert_int_equal(endless_cia402_decode_statusword(t.statusword), want[k]);
        assert_int_equal(t.actual_pos_cnt, k < 2 ? 1000 : 5555);
        assert_int_equal(t.torque_actual_permille, k < 2 ? 0 : 100);
        /* node 2 on the same bus answers the SYNC unchanged; bus 1's drive does not */
        assert_true(tpdo_of(n, 0, 2, &t));
        assert_int_equal(endless_cia402_decode_statusword(t.statusword),
                         ENDLESS_CIA402_SWITCH_ON_DISABLED);
        assert_int_equal(t.actual_pos_cnt, 2000);
        assert_false(tpdo_of(n, 1, 1, &t));
    }
    /* bus 1's SYNC: its drive answers as an FD frame */
    tx[0] = sync_on(1);
    uint32_t n = step(6000, tx, 1);
    assert_int_equal(n, 1);
    assert_int_equal(g_rx[0].bus, 1);
    assert_true(g_rx[0].frame.flags & ENDLESS_CAN_FLAG_FD);
    endless_canopen_tpdo1_t t;
    assert_true(tpdo_of(n, 1, 1, &t));
    assert_int_equal(t.actual_pos_cnt, 3000);
    /* quick stop leaves operation enabled: the target is no longer followed */
    tx[0] = rpdo(0, 1, ENDLESS_CIA402_CW_QUICK_STOP, 7777, 0);
    tx[1] = sync_on(0);
    n = step(7000, tx, 2);
    assert_true(tpdo_of(n, 0, 1, &t));
    assert_int_equal(endless_cia402_decode_statusword(t.statusword),
                     ENDLESS_CIA402_QUICK_STOP_ACTIVE);
    assert_int_equal(t.actual_pos_cnt, 5555);
}

static void test_dropped_and_refusals(void **state)
{
    (void)state;
    setup_drives();
    uint32_t n = 0;
    /* three boot-up heartbeats into room for two: one counted as dropped */
    assert_int_equal(endless_mcu_loopback_step(&g_lb, 0, NULL, 0, g_rx, 2, &n), ENDLESS_OK);
    assert_int_equal(n, 2);
    assert_int_equal(g_lb.dropped, 1);

    const int32_t pos[3] = {0, 0, 0};
    assert_int_equal(endless_mcu_loopback_init(NULL, &g_fw, pos), ENDLESS_E_ARG);
    assert_int_equal(endless_mcu_loopback_init(&g_lb, NULL, pos), ENDLESS_E_ARG);
    assert_int_equal(endless_mcu_loopback_init(&g_lb, &g_fw, NULL), ENDLESS_E_ARG);
    assert_int_equal(endless_mcu_loopback_step(NULL, 0, NULL, 0, g_rx, 2, &n), ENDLESS_E_ARG);
    assert_int_equal(endless_mcu_loopback_step(&g_lb, 0, NULL, 1, g_rx, 2, &n), ENDLESS_E_ARG);
    assert_int_equal(endless_mcu_loopback_step(&g_lb, 0, NULL, 0, NULL, 2, &n), ENDLESS_E_ARG);
    assert_int_equal(endless_mcu_loopback_step(&g_lb, 0, NULL, 0, g_rx, 2, NULL), ENDLESS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_boot_and_nmt),
        cmocka_unit_test(test_sdo),
        cmocka_unit_test(test_enable_and_follow),
        cmocka_unit_test(test_dropped_and_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
