/* drive.h, the reference CiA 402 drive, through the codec: master frames are encoded with
 * canopen.h, the drive's answers decoded with it. NMT and heartbeat, the SDO server and its
 * aborts, the CiA 402 state machine, the CSP limits, EMCY and quick stop, each fault hook. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>

#include <cmocka.h>

#include "endless/protocol/drive.h"

#define NODE 7u
#define CPM 130379.7

typedef struct {
    endless_drive_t d;
    endless_can_frame_t buf[8];
    endless_drive_tx_t tx;
    uint64_t t_us;
} rig_t;

static void clear(rig_t *r)
{
    r->tx.frame = r->buf;
    r->tx.cap = 8;
    r->tx.n = 0;
}

static void rig_init(rig_t *r, double lag_s)
{
    memset(r, 0, sizeof *r);
    endless_drive_config_t c;
    assert_int_equal(endless_drive_config_default(&c, NODE), ENDLESS_OK);
    c.lag_s = lag_s;
    assert_int_equal(endless_drive_init(&r->d, &c, 1000.0), ENDLESS_OK);
    clear(r);
}

static void rx(rig_t *r, const endless_can_frame_t *f)
{
    clear(r);
    assert_int_equal(endless_drive_poll(&r->d, r->t_us, &r->tx), ENDLESS_OK);
    assert_int_equal(endless_drive_receive(&r->d, f, r->t_us, &r->tx), ENDLESS_OK);
}

static void nmt(rig_t *r, uint8_t cmd, uint8_t node)
{
    endless_can_frame_t f;
    assert_int_equal(endless_canopen_encode_nmt(cmd, node, &f), ENDLESS_OK);
    rx(r, &f);
}

static endless_sdo_t sdo(rig_t *r, endless_sdo_cmd_t cmd, uint16_t index, uint8_t sub, uint8_t size,
                         uint32_t value);

/* endless's PDO1 layout written the CiA 301 way (what the firmware's start-up does), when the
 * drive is operational and still has its factory mapping */
static void endless_pdos(rig_t *r)
{
    if (r->d.nmt != ENDLESS_CANOPEN_HB_OPERATIONAL || r->d.od.rpdo.n == 3u) {
        return;
    }
    for (int tx = 0; tx < 2; tx++) {
        for (uint8_t k = 0; k < ENDLESS_CANOPEN_PDO1_CONFIG_STEPS; k++) {
            endless_sdo_t w;
            assert_int_equal(endless_canopen_pdo1_config(NODE, tx, 1, k, &w), ENDLESS_OK);
            assert_int_equal(sdo(r, w.cmd, w.index, w.subindex, w.size, w.value).cmd,
                             ENDLESS_SDO_DOWNLOAD_RSP);
        }
    }
}

static void do_sync(rig_t *r)
{
    endless_pdos(r);
    endless_can_frame_t f;
    assert_int_equal(endless_canopen_encode_sync(0, &f), ENDLESS_OK);
    rx(r, &f);
}

static void rpdo(rig_t *r, uint16_t cw, int32_t target, int16_t torque)
{
    endless_pdos(r);
    endless_canopen_rpdo1_t v = {cw, target, torque};
    endless_can_frame_t f;
    assert_int_equal(endless_canopen_encode_rpdo1(NODE, &v, 0, &f), ENDLESS_OK);
    rx(r, &f);
}

/* one SDO request; returns the answer (cmd ABORT with the code in value) */
static endless_sdo_t sdo(rig_t *r, endless_sdo_cmd_t cmd, uint16_t index, uint8_t sub, uint8_t size,
                         uint32_t value)
{
    endless_sdo_t s = {cmd, index, sub, size, value};
    endless_can_frame_t f;
    assert_int_equal(endless_canopen_encode_sdo(NODE, 1, &s, &f), ENDLESS_OK);
    rx(r, &f);
    assert_int_equal(r->tx.n, 1);
    endless_sdo_t a;
    uint8_t node = 0, to_drive = 1;
    assert_int_equal(endless_canopen_decode_sdo(&r->buf[0], &node, &to_drive, &a), ENDLESS_OK);
    assert_int_equal(node, NODE);
    assert_int_equal(to_drive, 0);
    assert_int_equal(a.index, index);
    assert_int_equal(a.subindex, sub);
    return a;
}

static uint32_t read_obj(rig_t *r, uint16_t index, uint8_t sub)
{
    const endless_sdo_t a = sdo(r, ENDLESS_SDO_UPLOAD_REQ, index, sub, 0, 0);
    assert_int_equal(a.cmd, ENDLESS_SDO_UPLOAD_RSP);
    return a.value;
}

static void expect_heartbeat(const endless_can_frame_t *f, uint8_t state)
{
    uint8_t node = 0, s = 0xFF;
    assert_int_equal(endless_canopen_decode_heartbeat(f, &node, &s), ENDLESS_OK);
    assert_int_equal(node, NODE);
    assert_int_equal(s, state);
}

static endless_canopen_tpdo1_t expect_tpdo(const rig_t *r, uint32_t k)
{
    assert_true(r->tx.n > k);
    endless_canopen_tpdo1_t v;
    uint8_t node = 0;
    assert_int_equal(endless_canopen_decode_tpdo1(&r->buf[k], &node, &v), ENDLESS_OK);
    assert_int_equal(node, NODE);
    return v;
}

/* boot, configure CSP, start, enable with the target at the position */
static void enable(rig_t *r)
{
    clear(r);
    assert_int_equal(endless_drive_poll(&r->d, r->t_us, &r->tx), ENDLESS_OK);
    assert_int_equal(sdo(r, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_MODE_OF_OPERATION, 0, 1,
                         ENDLESS_CANOPEN_MODE_CSP)
                         .cmd,
                     ENDLESS_SDO_DOWNLOAD_RSP);
    nmt(r, ENDLESS_CANOPEN_NMT_START, NODE);
    const int32_t p = endless_drive_position_cnt(&r->d);
    rpdo(r, ENDLESS_CIA402_CW_SHUTDOWN, p, 0);
    rpdo(r, ENDLESS_CIA402_CW_SWITCH_ON, p, 0);
    rpdo(r, ENDLESS_CIA402_CW_ENABLE_OPERATION, p, 0);
    assert_int_equal(r->d.cia, ENDLESS_CIA402_OPERATION_ENABLED);
}

static void test_init_checks(void **state)
{
    (void)state;
    endless_drive_t d;
    endless_drive_config_t c;
    assert_int_equal(endless_drive_config_default(NULL, 1), ENDLESS_E_ARG);
    assert_int_equal(endless_drive_config_default(&c, 1), ENDLESS_OK);
    assert_int_equal(endless_drive_init(NULL, &c, 0.0), ENDLESS_E_ARG);
    assert_int_equal(endless_drive_init(&d, &c, NAN), ENDLESS_E_RANGE);
    assert_int_equal(endless_drive_init(&d, &c, 3e9), ENDLESS_E_RANGE);
    c.node = 0;
    assert_int_equal(endless_drive_init(&d, &c, 0.0), ENDLESS_E_RANGE);
    c.node = 128;
    assert_int_equal(endless_drive_init(&d, &c, 0.0), ENDLESS_E_RANGE);
    c.node = 1;
    c.quick_stop_option = 5;
    assert_int_equal(endless_drive_init(&d, &c, 0.0), ENDLESS_E_RANGE);
    c.quick_stop_option = 2;
    c.max_speed_mps = 0.0;
    assert_int_equal(endless_drive_init(&d, &c, 0.0), ENDLESS_E_RANGE);
    c.lag_s = 0.0; /* ideal: no limits needed */
    assert_int_equal(endless_drive_init(&d, &c, 0.0), ENDLESS_OK);
    c.lag_s = -1.0;
    assert_int_equal(endless_drive_init(&d, &c, 0.0), ENDLESS_E_RANGE);
    c.lag_s = 0.01;
    c.max_speed_mps = 1.0;
    c.counts_per_m = INFINITY;
    assert_int_equal(endless_drive_init(&d, &c, 0.0), ENDLESS_E_RANGE);
    endless_drive_tx_t tx = {NULL, 0, 0};
    assert_int_equal(endless_drive_poll(NULL, 0, &tx), ENDLESS_E_ARG);
    assert_int_equal(endless_drive_receive(&d, NULL, 0, &tx), ENDLESS_E_ARG);
    assert_int_equal(endless_drive_emcy(&d, 0, &tx), ENDLESS_E_ARG);
}

static void test_nmt_heartbeat(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r, 0.01);
    assert_int_equal(r.d.nmt, ENDLESS_CANOPEN_HB_BOOTUP);
    assert_int_equal(endless_drive_next_due_us(&r.d), 0);
    /* a frame before the boot is not heard */
    endless_can_frame_t f;
    endless_canopen_encode_nmt(ENDLESS_CANOPEN_NMT_START, 0, &f);
    assert_int_equal(endless_drive_receive(&r.d, &f, 0, &r.tx), ENDLESS_OK);
    assert_int_equal(r.d.nmt, ENDLESS_CANOPEN_HB_BOOTUP);
    r.t_us = 1000;
    clear(&r);
    endless_drive_poll(&r.d, r.t_us, &r.tx);
    assert_int_equal(r.tx.n, 1);
    expect_heartbeat(&r.buf[0], ENDLESS_CANOPEN_HB_BOOTUP);
    assert_int_equal(r.d.nmt, ENDLESS_CANOPEN_HB_PREOP);
    assert_int_equal(endless_drive_next_due_us(&r.d), 51000);
    /* heartbeat every 50 ms with the NMT state; not before it is due */
    r.t_us = 50999;
    clear(&r);
    endless_drive_poll(&r.d, r.t_us, &r.tx);
    assert_int_equal(r.tx.n, 0);
    r.t_us = 51000;
    endless_drive_poll(&r.d, r.t_us, &r.tx);
    assert_int_equal(r.tx.n, 1);
    expect_heartbeat(&r.buf[0], ENDLESS_CANOPEN_HB_PREOP);
    /* a late poll sends one heartbeat, not a burst, and the next comes a period later */
    r.t_us = 400000;
    clear(&r);
    endless_drive_poll(&r.d, r.t_us, &r.tx);
    assert_int_equal(r.tx.n, 1);
    assert_int_equal(endless_drive_next_due_us(&r.d), 400000);
    clear(&r);
    endless_drive_poll(&r.d, r.t_us, &r.tx);
    assert_int_equal(r.tx.n, 1);
    assert_int_equal(endless_drive_next_due_us(&r.d), 450000);
    /* start / stop / pre-op; another node's NMT is not ours */
    nmt(&r, ENDLESS_CANOPEN_NMT_START, NODE + 1);
    assert_int_equal(r.d.nmt, ENDLESS_CANOPEN_HB_PREOP);
    nmt(&r, ENDLESS_CANOPEN_NMT_START, 0);
    assert_int_equal(r.d.nmt, ENDLESS_CANOPEN_HB_OPERATIONAL);
    nmt(&r, ENDLESS_CANOPEN_NMT_STOP, NODE);
    assert_int_equal(r.d.nmt, ENDLESS_CANOPEN_HB_STOPPED);
    /* stopped: no SDO answer */
    endless_sdo_t s = {ENDLESS_SDO_UPLOAD_REQ, 0x1000, 0, 0, 0};
    endless_canopen_encode_sdo(NODE, 1, &s, &f);
    rx(&r, &f);
    assert_int_equal(r.tx.n, 0);
    nmt(&r, ENDLESS_CANOPEN_NMT_PREOP, NODE);
    assert_int_equal(r.d.nmt, ENDLESS_CANOPEN_HB_PREOP);
    /* heartbeat written by SDO (0 = off); reset communication brings back the boot value */
    assert_int_equal(
        sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_CANOPEN_OD_HEARTBEAT_PRODUCER, 0, 2, 0).cmd,
        ENDLESS_SDO_DOWNLOAD_RSP);
    assert_int_equal(endless_drive_next_due_us(&r.d), UINT64_MAX);
    nmt(&r, ENDLESS_CANOPEN_NMT_RESET_COMM, NODE);
    assert_int_equal(r.tx.n, 1);
    expect_heartbeat(&r.buf[0], ENDLESS_CANOPEN_HB_BOOTUP);
    assert_int_equal(r.d.heartbeat_ms, 50);
    /* a malformed NMT frame is reported */
    endless_canopen_encode_nmt(ENDLESS_CANOPEN_NMT_START, 0, &f);
    f.len = 1;
    assert_int_equal(endless_drive_receive(&r.d, &f, r.t_us, &r.tx), ENDLESS_E_RANGE);
    assert_int_equal(r.d.stats.bad_frames, 1);
}

static void test_reset_node(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r, 0.0);
    enable(&r);
    rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, 5000, 300);
    do_sync(&r);
    assert_int_equal(endless_drive_position_cnt(&r.d), 5000);
    nmt(&r, ENDLESS_CANOPEN_NMT_RESET, 0);
    assert_int_equal(r.tx.n, 1);
    expect_heartbeat(&r.buf[0], ENDLESS_CANOPEN_HB_BOOTUP);
    assert_int_equal(r.d.nmt, ENDLESS_CANOPEN_HB_PREOP);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_SWITCH_ON_DISABLED);
    assert_int_equal(r.d.mode, 0);
    assert_int_equal(r.d.torque_offset_permille, 0);
    assert_int_equal(r.d.target_cnt, 5000); /* the winch keeps its position */
    /* a power cycle is the same */
    enable(&r);
    clear(&r);
    assert_int_equal(endless_drive_reset(&r.d, r.t_us, &r.tx), ENDLESS_OK);
    assert_int_equal(r.tx.n, 1);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_SWITCH_ON_DISABLED);
}

static void test_sdo_server(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r, 0.01);
    clear(&r);
    endless_drive_poll(&r.d, 0, &r.tx);
    assert_int_equal(read_obj(&r, 0x1000, 0), ENDLESS_DRIVE_DEVICE_TYPE);
    assert_int_equal(read_obj(&r, 0x1001, 0), 0);
    assert_int_equal(read_obj(&r, 0x1017, 0), 50);
    assert_int_equal(read_obj(&r, 0x6041, 0) & 0x4F, 0x40); /* switch on disabled */
    assert_int_equal(read_obj(&r, 0x6064, 0), 1000);
    assert_int_equal(read_obj(&r, 0x6076, 0), 2000);
    assert_int_equal(read_obj(&r, 0x607A, 0), 1000);
    assert_int_equal(read_obj(&r, 0x60C2, 2), 0xFD); /* -3 */
    /* writes, read back */
    const struct {
        uint16_t index;
        uint8_t sub, size;
        uint32_t value;
    } w[] = {{0x1017, 0, 2, 20},      {0x6060, 0, 1, 8}, {0x607A, 0, 4, 0xFFFFFFF0u},
             {0x60B2, 0, 2, 0xFF38u}, {0x60C2, 1, 1, 2}, {0x60C2, 2, 1, 0xFCu}};
    for (size_t k = 0; k < sizeof w / sizeof w[0]; k++) {
        assert_int_equal(
            sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, w[k].index, w[k].sub, w[k].size, w[k].value).cmd,
            ENDLESS_SDO_DOWNLOAD_RSP);
        const endless_sdo_t a = sdo(&r, ENDLESS_SDO_UPLOAD_REQ, w[k].index, w[k].sub, 0, 0);
        assert_int_equal(a.cmd, ENDLESS_SDO_UPLOAD_RSP);
        assert_int_equal(a.size, w[k].size);
        assert_int_equal(a.value, w[k].value);
    }
    assert_int_equal(r.d.mode, 8);
    assert_int_equal(read_obj(&r, 0x6061, 0), 8);
    assert_int_equal(r.d.target_cnt, -16);
    assert_int_equal(r.d.torque_offset_permille, -200);
    assert_int_equal(r.d.interp_exp, -4);
    assert_int_equal(r.d.stats.sdo_writes, 6);
    /* controlword by SDO runs the state machine */
    assert_int_equal(
        sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x6040, 0, 2, ENDLESS_CIA402_CW_SHUTDOWN).cmd,
        ENDLESS_SDO_DOWNLOAD_RSP);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_READY_TO_SWITCH_ON);
    assert_int_equal(read_obj(&r, 0x6040, 0), ENDLESS_CIA402_CW_SHUTDOWN);
    /* aborts with the CiA 301 codes */
    const struct {
        endless_sdo_cmd_t cmd;
        uint16_t index;
        uint8_t sub, size;
        uint32_t value, code;
    } bad[] = {
        {ENDLESS_SDO_UPLOAD_REQ, 0x2000, 0, 0, 0, ENDLESS_CANOPEN_SDO_ABORT_NO_OBJECT},
        {ENDLESS_SDO_DOWNLOAD_REQ, 0x6503, 0, 4, 1, ENDLESS_CANOPEN_SDO_ABORT_NO_OBJECT},
        {ENDLESS_SDO_DOWNLOAD_REQ, 0x6502, 0, 4, 1, ENDLESS_DRIVE_SDO_ABORT_READ_ONLY},
        {ENDLESS_SDO_UPLOAD_REQ, 0x60C2, 3, 0, 0, ENDLESS_CANOPEN_SDO_ABORT_NO_SUBINDEX},
        {ENDLESS_SDO_UPLOAD_REQ, 0x1017, 1, 0, 0, ENDLESS_CANOPEN_SDO_ABORT_NO_SUBINDEX},
        {ENDLESS_SDO_DOWNLOAD_REQ, 0x6041, 0, 2, 0, ENDLESS_DRIVE_SDO_ABORT_READ_ONLY},
        {ENDLESS_SDO_DOWNLOAD_REQ, 0x1000, 0, 4, 0, ENDLESS_DRIVE_SDO_ABORT_READ_ONLY},
        {ENDLESS_SDO_DOWNLOAD_REQ, 0x1017, 0, 4, 10, ENDLESS_CANOPEN_SDO_ABORT_LENGTH},
        {ENDLESS_SDO_DOWNLOAD_REQ, 0x6060, 0, 2, 8, ENDLESS_CANOPEN_SDO_ABORT_LENGTH},
        {ENDLESS_SDO_DOWNLOAD_REQ, 0x60B2, 0, 2, 1001, ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        const endless_sdo_t a =
            sdo(&r, bad[k].cmd, bad[k].index, bad[k].sub, bad[k].size, bad[k].value);
        assert_int_equal(a.cmd, ENDLESS_SDO_ABORT);
        assert_int_equal(a.value, bad[k].code);
    }
    assert_int_equal(r.d.torque_offset_permille, -200); /* untouched by the refused write */
    /* an abort from the client gets no answer; another node's request is not ours */
    endless_sdo_t s = {ENDLESS_SDO_ABORT, 0x1017, 0, 0, ENDLESS_CANOPEN_SDO_ABORT_COMMAND};
    endless_can_frame_t f;
    endless_canopen_encode_sdo(NODE, 1, &s, &f);
    rx(&r, &f);
    assert_int_equal(r.tx.n, 0);
    s.cmd = ENDLESS_SDO_UPLOAD_REQ;
    endless_canopen_encode_sdo(NODE + 1, 1, &s, &f);
    rx(&r, &f);
    assert_int_equal(r.tx.n, 0);
    /* a segmented transfer is refused by the codec: a bad frame, no answer */
    endless_canopen_encode_sdo(NODE, 1, &s, &f);
    f.data[0] = 0x20;
    assert_int_equal(endless_drive_receive(&r.d, &f, 0, &r.tx), ENDLESS_E_RANGE);
}

static void test_state_machine(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r, 0.0);
    clear(&r);
    endless_drive_poll(&r.d, 0, &r.tx);
    /* pre-operational: RPDOs are not taken */
    rpdo(&r, ENDLESS_CIA402_CW_SHUTDOWN, 1000, 0);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_SWITCH_ON_DISABLED);
    assert_int_equal(r.d.stats.rpdos, 0);
    do_sync(&r);
    assert_int_equal(r.tx.n, 0); /* and no TPDO */
    enable(&r);
    do_sync(&r);
    endless_canopen_tpdo1_t t = expect_tpdo(&r, 0);
    assert_int_equal(endless_cia402_decode_statusword(t.statusword),
                     ENDLESS_CIA402_OPERATION_ENABLED);
    assert_int_equal(t.statusword & 0x1600, ENDLESS_DRIVE_SW_REMOTE |
                                                ENDLESS_DRIVE_SW_TARGET_REACHED |
                                                ENDLESS_DRIVE_SW_FOLLOWING);
    /* back down: disable voltage */
    rpdo(&r, ENDLESS_CIA402_CW_DISABLE_VOLTAGE, 1000, 0);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_SWITCH_ON_DISABLED);
    /* an RPDO with the torque offset out of range is refused and counted */
    endless_can_frame_t f;
    endless_canopen_rpdo1_t v = {ENDLESS_CIA402_CW_SHUTDOWN, 0, 0};
    endless_canopen_encode_rpdo1(NODE, &v, 0, &f);
    f.data[6] = 0xE9; /* 1001 */
    f.data[7] = 0x03;
    assert_int_equal(endless_drive_receive(&r.d, &f, 0, &r.tx), ENDLESS_E_RANGE);
    f.len = 6;
    assert_int_equal(endless_drive_receive(&r.d, &f, 0, &r.tx), ENDLESS_E_RANGE);
    assert_int_equal(r.d.stats.rpdo_bad, 2);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_SWITCH_ON_DISABLED);
}

static void test_csp_ideal(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r, 0.0);
    enable(&r);
    r.t_us += 2000;
    rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, 900000, 250);
    assert_int_equal(endless_drive_position_cnt(&r.d), 1000); /* moves at the SYNC */
    do_sync(&r);
    const endless_canopen_tpdo1_t t = expect_tpdo(&r, 0);
    assert_int_equal(t.actual_pos_cnt, 900000);
    assert_int_equal(t.torque_actual_permille, 250);
    assert_int_equal(r.d.stats.target_jumps, 0);
}

static void test_csp_limits(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r, 0.01);
    enable(&r);
    const double vmax = 1.0 * CPM, amax = 5.0 * CPM, dt = 0.002;
    const int32_t target = 1000 + (int32_t)(0.5 * CPM); /* 0.5 m away */
    rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, target, 0);
    assert_int_equal(r.d.stats.target_jumps, 1); /* more than 0.1 s at the speed limit */
    double v_prev = 0.0, v_peak = 0.0, p_prev = r.d.pos_cnt;
    int stalled = 0;
    for (int k = 0; k < 2000; k++) {
        r.t_us += 2000;
        do_sync(&r);
        const double v = r.d.vel_cnt_s;
        /* acceleration and speed limits */
        assert_true(fabs(v - v_prev) <= amax * (k == 0 ? 0.001 : dt) * (1.0 + 1e-9));
        assert_true(fabs(v) <= vmax * (1.0 + 1e-12));
        /* the braking bound holds to within the last acceleration step: under a count */
        assert_true(r.d.pos_cnt <= (double)target + 1.0);
        assert_true(r.d.pos_cnt >= p_prev - 1.0);
        v_peak = fmax(v_peak, v);
        v_prev = v;
        p_prev = r.d.pos_cnt;
        stalled += v == 0.0;
    }
    assert_true(v_peak >= 0.999 * vmax); /* 0.5 m needs the speed limit */
    assert_true(fabs(r.d.pos_cnt - target) < 1.0);
    assert_true(stalled > 0);
    do_sync(&r);
    const endless_canopen_tpdo1_t t = expect_tpdo(&r, 0);
    assert_int_equal(t.actual_pos_cnt, target);
    assert_true(t.statusword & ENDLESS_DRIVE_SW_TARGET_REACHED);
    /* first-order lag: from rest, a small step closes like 1 - exp(-t / lag) (no limit acts) */
    const double p0 = r.d.pos_cnt;
    rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, target + 100, 0);
    r.t_us += 2000;
    do_sync(&r);
    const double moved = r.d.pos_cnt - p0;
    assert_true(moved > 0.0 && moved < 100.0 * (1.0 - exp(-0.2)) + 1e-9);
    /* torque actual = offset + 10000 per mille per metre of following error */
    rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, (int32_t)lround(r.d.pos_cnt + 0.01 * CPM), 100);
    assert_int_equal(endless_drive_torque_permille(&r.d), 200);
    rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, (int32_t)lround(r.d.pos_cnt + 1.0 * CPM), 100);
    assert_int_equal(endless_drive_torque_permille(&r.d), 1000); /* clamped */
}

static void test_emcy_fault_reset(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r, 0.01);
    enable(&r);
    const int32_t target = 1000 + (int32_t)(0.2 * CPM);
    rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, target, 0);
    for (int k = 0; k < 50; k++) {
        r.t_us += 2000;
        do_sync(&r);
    }
    assert_true(r.d.vel_cnt_s > 0.0);
    clear(&r);
    assert_int_equal(endless_drive_emcy(&r.d, 0x2310, &r.tx), ENDLESS_OK);
    assert_int_equal(r.tx.n, 1);
    endless_canopen_emcy_t e;
    uint8_t node = 0;
    assert_int_equal(endless_canopen_decode_emcy(&r.buf[0], &node, &e), ENDLESS_OK);
    assert_int_equal(e.error_code, 0x2310);
    assert_int_equal(e.error_register, 0x01);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_FAULT_REACTION_ACTIVE); /* it was moving */
    assert_int_equal(read_obj(&r, 0x1001, 0), 1);
    int k = 0;
    while (r.d.cia == ENDLESS_CIA402_FAULT_REACTION_ACTIVE && k++ < 1000) {
        r.t_us += 2000;
        do_sync(&r);
    }
    assert_int_equal(r.d.cia, ENDLESS_CIA402_FAULT);
    assert_true(r.d.vel_cnt_s == 0.0);
    assert_true(r.d.pos_cnt < target); /* it braked, it did not go on to the target */
    do_sync(&r);
    assert_int_equal(endless_drive_torque_permille(&r.d), 0);
    assert_int_equal(endless_cia402_decode_statusword(expect_tpdo(&r, 0).statusword),
                     ENDLESS_CIA402_FAULT);
    /* fault reset on the rising edge of bit 7: EMCY 0x0000 */
    const int32_t p = endless_drive_position_cnt(&r.d);
    rpdo(&r, ENDLESS_CIA402_CW_FAULT_RESET, p, 0);
    assert_int_equal(r.tx.n, 1);
    assert_int_equal(endless_canopen_decode_emcy(&r.buf[0], &node, &e), ENDLESS_OK);
    assert_int_equal(e.error_code, 0);
    assert_int_equal(r.d.error_register, 0);
    assert_int_equal(r.d.stats.fault_resets, 1);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_SWITCH_ON_DISABLED);
    rpdo(&r, ENDLESS_CIA402_CW_FAULT_RESET, p, 0); /* no edge: nothing */
    assert_int_equal(r.tx.n, 0);
    /* at a stand, an EMCY goes straight to FAULT */
    enable(&r);
    clear(&r);
    endless_drive_emcy(&r.d, 0x7500, &r.tx);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_FAULT);
}

static void test_quick_stop(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r, 0.01);
    enable(&r);
    rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, 1000 + (int32_t)(0.2 * CPM), 0);
    for (int k = 0; k < 50; k++) {
        r.t_us += 2000;
        do_sync(&r);
    }
    rpdo(&r, ENDLESS_CIA402_CW_QUICK_STOP, endless_drive_position_cnt(&r.d), 0);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_QUICK_STOP_ACTIVE);
    int k = 0;
    while (r.d.cia == ENDLESS_CIA402_QUICK_STOP_ACTIVE && k++ < 1000) {
        r.t_us += 2000;
        do_sync(&r);
    }
    assert_int_equal(r.d.cia, ENDLESS_CIA402_SWITCH_ON_DISABLED); /* option 2 */
    assert_true(k > 1);                                           /* it took a deceleration */
    /* option 6 stays in quick stop active */
    endless_drive_config_t c = r.d.cfg;
    c.quick_stop_option = 6;
    c.lag_s = 0.0;
    assert_int_equal(endless_drive_init(&r.d, &c, 0.0), ENDLESS_OK);
    enable(&r);
    rpdo(&r, ENDLESS_CIA402_CW_QUICK_STOP, 0, 0);
    for (k = 0; k < 10; k++) {
        r.t_us += 2000;
        do_sync(&r);
    }
    assert_int_equal(r.d.cia, ENDLESS_CIA402_QUICK_STOP_ACTIVE);
}

static void test_hooks(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r, 0.0);
    enable(&r);
    /* silent: hears and sends nothing, the winch moves on */
    rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, 2000, 0);
    r.d.fault.silent = 1;
    do_sync(&r);
    assert_int_equal(r.tx.n, 0);
    assert_int_equal(endless_drive_position_cnt(&r.d), 2000);
    rpdo(&r, ENDLESS_CIA402_CW_DISABLE_VOLTAGE, 2000, 0);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_OPERATION_ENABLED);
    r.t_us += 100000;
    clear(&r);
    endless_drive_poll(&r.d, r.t_us, &r.tx);
    assert_int_equal(r.tx.n, 0);
    r.d.fault.silent = 0;
    /* heartbeat stop: no heartbeat, TPDOs as usual */
    r.d.fault.heartbeat_stop = 1;
    r.t_us += 100000;
    clear(&r);
    endless_drive_poll(&r.d, r.t_us, &r.tx);
    assert_int_equal(r.tx.n, 0);
    do_sync(&r);
    assert_int_equal(r.tx.n, 1);
    r.d.fault.heartbeat_stop = 0;
    r.t_us += 100000;
    clear(&r);
    endless_drive_poll(&r.d, r.t_us, &r.tx);
    assert_int_equal(r.tx.n, 1);
    expect_heartbeat(&r.buf[0], ENDLESS_CANOPEN_HB_OPERATIONAL);
    /* frozen: the target is not followed */
    r.d.fault.frozen = 1;
    rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, 3000, 0);
    do_sync(&r);
    assert_int_equal(expect_tpdo(&r, 0).actual_pos_cnt, 2000);
    r.d.fault.frozen = 0;
    do_sync(&r);
    assert_int_equal(expect_tpdo(&r, 0).actual_pos_cnt, 3000);
    /* ignore SDO: no answer, but the request is counted */
    r.d.fault.ignore_sdo = 1;
    const uint32_t writes = r.d.stats.sdo_writes;
    endless_sdo_t s = {ENDLESS_SDO_DOWNLOAD_REQ, 0x6060, 0, 1, 8};
    endless_can_frame_t f;
    endless_canopen_encode_sdo(NODE, 1, &s, &f);
    rx(&r, &f);
    assert_int_equal(r.tx.n, 0);
    assert_int_equal(r.d.stats.sdo_writes, writes + 1);
    r.d.fault.ignore_sdo = 0;
    /* abort an index: writes to it abort with the code (value range by default); reads work */
    r.d.fault.abort_index = 0x60C2;
    endless_sdo_t a = sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x60C2, 1, 1, 2);
    assert_int_equal(a.cmd, ENDLESS_SDO_ABORT);
    assert_int_equal(a.value, ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE);
    r.d.fault.abort_code = 0x08000020u;
    a = sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x60C2, 2, 1, 0xFD);
    assert_int_equal(a.value, 0x08000020u);
    assert_int_equal(read_obj(&r, 0x60C2, 1), 0);
    assert_int_equal(sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x6060, 0, 1, 8).cmd,
                     ENDLESS_SDO_DOWNLOAD_RSP);
    r.d.fault.abort_index = 0;
    /* no enable: the controlword is ignored, the target still taken */
    r.d.fault.no_enable = 1;
    rpdo(&r, ENDLESS_CIA402_CW_DISABLE_VOLTAGE, 3500, 0);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_OPERATION_ENABLED);
    r.d.fault.no_enable = 0;
    rpdo(&r, ENDLESS_CIA402_CW_DISABLE_VOLTAGE, 3500, 0);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_SWITCH_ON_DISABLED);
}

static void test_late_tpdo(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r, 0.0);
    enable(&r);
    r.d.heartbeat_ms = 0;
    r.d.fault.late_tpdo_us = 5000;
    for (int k = 0; k < 3; k++) {
        rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, 1000 + k, 0);
        do_sync(&r);
        assert_int_equal(r.tx.n, 0);
        r.t_us += 2000;
    }
    /* t = 6 ms: the TPDO of 0 ms is due (5 ms), those of 2 and 4 ms not yet */
    assert_int_equal(endless_drive_next_due_us(&r.d), r.t_us - 6000 + 5000);
    clear(&r);
    endless_drive_poll(&r.d, r.t_us, &r.tx);
    assert_int_equal(r.tx.n, 1);
    assert_int_equal(expect_tpdo(&r, 0).actual_pos_cnt, 1000);
    r.t_us += 4000;
    clear(&r);
    endless_drive_poll(&r.d, r.t_us, &r.tx);
    assert_int_equal(r.tx.n, 2);
    assert_int_equal(expect_tpdo(&r, 0).actual_pos_cnt, 1001);
    assert_int_equal(expect_tpdo(&r, 1).actual_pos_cnt, 1002);
    /* more than the ring holds: dropped and counted */
    r.d.fault.late_tpdo_us = 10000000;
    for (uint32_t k = 0; k < ENDLESS_DRIVE_LATE_MAX + 3; k++) {
        r.t_us += 2000;
        do_sync(&r);
    }
    assert_int_equal(r.d.stats.late_dropped, 3);
    /* a full output buffer drops and counts */
    r.d.fault.late_tpdo_us = 0;
    r.tx.cap = 0;
    r.tx.n = 0;
    endless_can_frame_t f;
    endless_canopen_encode_sync(0, &f);
    endless_drive_receive(&r.d, &f, r.t_us, &r.tx);
    assert_int_equal(r.d.stats.tx_dropped, 1);
}

/* the object dictionary side: factory PDO mapping that is not endless's, the CiA 301 rules of
 * the mapping, identity, 0x6502, the heartbeat consumer with the 0x6007 reaction, resets */
static void test_pdo_mapping(void **state)
{
    (void)state;
    rig_t r;
    rig_init(&r, 0.0);
    clear(&r);
    endless_drive_poll(&r.d, 0, &r.tx);
    /* factory: RPDO1 = controlword only, TPDO1 = statusword only, type 255 */
    assert_int_equal(read_obj(&r, 0x1600, 0), 1);
    assert_int_equal(read_obj(&r, 0x1600, 1), 0x60400010u);
    assert_int_equal(read_obj(&r, 0x1A00, 0), 1);
    assert_int_equal(read_obj(&r, 0x1A00, 1), 0x60410010u);
    assert_int_equal(read_obj(&r, 0x1800, 2), 255);
    assert_int_equal(read_obj(&r, 0x1400, 1), 0x200u + NODE);
    assert_int_equal(read_obj(&r, 0x1018, 1), ENDLESS_DRIVE_VENDOR_ID);
    assert_int_equal(read_obj(&r, 0x1018, 4), ENDLESS_DRIVE_SERIAL_BASE + NODE);
    assert_int_equal(read_obj(&r, 0x6502, 0) & 0x80u, 0x80u);
    nmt(&r, ENDLESS_CANOPEN_NMT_START, NODE);
    /* endless's 8-byte RPDO1 against the factory mapping: not processed, EMCY 0x8210 */
    endless_canopen_rpdo1_t v = {ENDLESS_CIA402_CW_SHUTDOWN, 0, 0};
    endless_can_frame_t f;
    endless_canopen_encode_rpdo1(NODE, &v, 0, &f);
    clear(&r);
    assert_int_equal(endless_drive_receive(&r.d, &f, r.t_us, &r.tx), ENDLESS_E_RANGE);
    assert_int_equal(r.d.stats.rpdo_bad, 1);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_SWITCH_ON_DISABLED);
    assert_int_equal(r.tx.n, 1);
    endless_canopen_emcy_t e;
    uint8_t n = 0;
    assert_int_equal(endless_canopen_decode_emcy(&r.buf[0], &n, &e), ENDLESS_OK);
    assert_int_equal(e.error_code, ENDLESS_DRIVE_EMCY_PDO_LENGTH);
    /* the factory RPDO1 (2 bytes) works; the event-driven TPDO1 of 2 bytes follows */
    f.len = 2;
    f.data[0] = ENDLESS_CIA402_CW_SHUTDOWN;
    f.data[1] = 0;
    rx(&r, &f);
    assert_int_equal(r.d.cia, ENDLESS_CIA402_READY_TO_SWITCH_ON);
    assert_int_equal(r.tx.n, 1);
    assert_int_equal(r.buf[0].id, 0x180u + NODE);
    assert_int_equal(r.buf[0].len, 2);
    /* CiA 301 rules: no mapping change while the PDO is valid, no entry while the count is not
     * 0, only mappable objects, at most 64 bits */
    endless_sdo_t a = sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x1600, 0, 1, 0);
    assert_true(a.cmd == ENDLESS_SDO_ABORT && a.value == ENDLESS_CANOPEN_SDO_ABORT_STATE);
    a = sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x1400, 1, 4, 0x80000200u + NODE);
    assert_int_equal(a.cmd, ENDLESS_SDO_DOWNLOAD_RSP);
    a = sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x1600, 1, 4, 0x607A0020u);
    assert_true(a.cmd == ENDLESS_SDO_ABORT && a.value == ENDLESS_CANOPEN_SDO_ABORT_STATE);
    assert_int_equal(sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x1600, 0, 1, 0).cmd,
                     ENDLESS_SDO_DOWNLOAD_RSP);
    assert_int_equal(sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x1600, 1, 4, 0x60410010u).cmd,
                     ENDLESS_SDO_DOWNLOAD_RSP);
    a = sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x1600, 0, 1, 1); /* statusword into an RPDO */
    assert_true(a.cmd == ENDLESS_SDO_ABORT && a.value == ENDLESS_CANOPEN_SDO_ABORT_NOT_MAPPABLE);
    for (uint8_t k = 1; k <= 3; k++) {
        assert_int_equal(sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x1600, k, 4, 0x607A0020u).cmd,
                         ENDLESS_SDO_DOWNLOAD_RSP);
    }
    a = sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x1600, 0, 1, 3); /* 96 bits */
    assert_true(a.cmd == ENDLESS_SDO_ABORT && a.value == ENDLESS_CANOPEN_SDO_ABORT_PDO_LENGTH);
    a = sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x1400, 1, 4, 0x205u + NODE); /* another node's id */
    assert_true(a.cmd == ENDLESS_SDO_ABORT && a.value == ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE);
    /* endless's layout, written the CiA 301 way: the 8-byte RPDO1 and TPDO1 every SYNC */
    endless_pdos(&r);
    assert_int_equal(read_obj(&r, 0x1600, 3), 0x60B20010u);
    assert_int_equal(read_obj(&r, 0x1800, 2), 1);
    do_sync(&r);
    (void)expect_tpdo(&r, 0);
    /* TPDO type 2: after every second SYNC */
    assert_int_equal(sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x1800, 2, 1, 2).cmd,
                     ENDLESS_SDO_DOWNLOAD_RSP);
    int tpdos = 0;
    for (int k = 0; k < 6; k++) {
        do_sync(&r);
        tpdos += (int)r.tx.n;
    }
    assert_int_equal(tpdos, 3);
    /* the hooks: another identity, a read-back that differs */
    r.d.fault.wrong_identity = 1;
    assert_int_equal(read_obj(&r, 0x1018, 2), ENDLESS_DRIVE_PRODUCT_CODE + 1u);
    r.d.fault.bad_readback = 1;
    assert_int_equal(read_obj(&r, 0x1600, 1), 0x60400110u);
    r.d.fault.abort_upload_index = 0x1018;
    a = sdo(&r, ENDLESS_SDO_UPLOAD_REQ, 0x1018, 1, 0, 0);
    assert_true(a.cmd == ENDLESS_SDO_ABORT && a.value == ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE);
    memset(&r.d.fault, 0, sizeof r.d.fault);
    /* reset communication: the factory communication objects again */
    nmt(&r, ENDLESS_CANOPEN_NMT_RESET_COMM, NODE);
    assert_int_equal(read_obj(&r, 0x1600, 0), 1);
    assert_int_equal(read_obj(&r, 0x1800, 2), 255);
}

static void test_heartbeat_consumer(void **state)
{
    (void)state;
    for (int option = 1; option <= 3; option++) {
        rig_t r;
        rig_init(&r, 0.0);
        enable(&r);
        assert_int_equal(sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x6007, 0, 2, (uint32_t)option).cmd,
                         ENDLESS_SDO_DOWNLOAD_RSP);
        assert_int_equal(sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, 0x1016, 1, 4, (127u << 16) | 100u).cmd,
                         ENDLESS_SDO_DOWNLOAD_RSP);
        endless_can_frame_t hb;
        assert_int_equal(endless_canopen_encode_heartbeat(127, ENDLESS_CANOPEN_HB_OPERATIONAL, &hb),
                         ENDLESS_OK);
        /* not armed before the first heartbeat; then each one resets the consumer */
        r.t_us += 500000;
        clear(&r);
        endless_drive_poll(&r.d, r.t_us, &r.tx);
        assert_int_equal(r.d.cia, ENDLESS_CIA402_OPERATION_ENABLED);
        for (int k = 0; k < 5; k++) {
            rx(&r, &hb);
            r.t_us += 90000;
            clear(&r);
            endless_drive_poll(&r.d, r.t_us, &r.tx);
            assert_int_equal(r.d.cia, ENDLESS_CIA402_OPERATION_ENABLED);
        }
        r.t_us += 20000; /* 110 ms since the last one */
        clear(&r);
        endless_drive_poll(&r.d, r.t_us, &r.tx);
        const endless_cia402_state_t want[4] = {ENDLESS_CIA402_UNKNOWN, ENDLESS_CIA402_FAULT,
                                                ENDLESS_CIA402_SWITCH_ON_DISABLED,
                                                ENDLESS_CIA402_QUICK_STOP_ACTIVE};
        assert_int_equal(r.d.cia, want[option]);
        assert_true((r.d.error_register & 0x10u) != 0u);
        int emcy = 0;
        for (uint32_t k = 0; k < r.tx.n; k++) {
            endless_canopen_emcy_t e;
            uint8_t n = 0;
            if (endless_canopen_decode_emcy(&r.buf[k], &n, &e) == ENDLESS_OK &&
                e.error_code == ENDLESS_DRIVE_EMCY_HEARTBEAT) {
                emcy++;
            }
        }
        assert_int_equal(emcy, 1);
        /* once per loss */
        r.t_us += 200000;
        clear(&r);
        endless_drive_poll(&r.d, r.t_us, &r.tx);
        assert_int_equal(r.tx.n, 1); /* only its own heartbeat */
    }
}

/* sync_for: n SYNCs 2 ms apart */
static void sync_for(rig_t *r, int n)
{
    for (int k = 0; k < n; k++) {
        r->t_us += 2000u;
        do_sync(r);
    }
}

/* issue 15 item 3: the position loop has a finite stiffness, the cable a load (> 0 pulls the
 * cable out, toward more counts). The holding feed-forward -load leaves no following error and
 * a torque actual of -load; the wrong sign (+load, what winch.c sent before) leaves a
 * following error of 2 load / stiffness and a torque actual of the sign opposite to the
 * offset. */
static void test_feedforward_sign(void **state)
{
    (void)state;
    const double k_per_m = 2.0e5;
    const double load = 300.0;
    for (int sign = -1; sign <= 1; sign += 2) {
        rig_t r;
        memset(&r, 0, sizeof r);
        endless_drive_config_t c;
        assert_int_equal(endless_drive_config_default(&c, NODE), ENDLESS_OK);
        c.lag_s = 0.004;
        c.heartbeat_ms = 0;
        c.torque_permille_per_m = k_per_m;
        assert_int_equal(endless_drive_init(&r.d, &c, 100000.0), ENDLESS_OK);
        clear(&r);
        r.d.load_permille = load;
        enable(&r);
        for (int n = 0; n < 200; n++) { /* 0.4 s: settled */
            rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, 100000, (int16_t)(sign * (int)load));
            r.t_us += 2000u;
            do_sync(&r);
        }
        const endless_canopen_tpdo1_t v = expect_tpdo(&r, 0);
        const double err_m = (double)(v.actual_pos_cnt - 100000) / CPM;
        if (sign < 0) {
            assert_true(fabs(err_m) < 2.0 / CPM);
            assert_true(abs(v.torque_actual_permille + (int)load) <= 2);
        } else {
            /* the cable paid out by 2 load / stiffness = 3 mm, torque actual still -load */
            assert_true(fabs(err_m - 2.0 * load / k_per_m) < 2.0 / CPM);
            assert_true(v.torque_actual_permille < 0);
            assert_true(abs(v.torque_actual_permille + (int)load) <= 2);
        }
    }
}

/* the brake: applied (by the drive with the power stage off, by controlword bit 14, or by
 * 0x60FE:1 bit 0) it holds after its engage time; a winch with the power off and an open
 * brake runs out under its load */
static void test_brake(void **state)
{
    (void)state;
    for (uint8_t mode = ENDLESS_DRIVE_BRAKE_CONTROLWORD; mode <= ENDLESS_DRIVE_BRAKE_OUTPUT;
         mode++) {
        rig_t r;
        memset(&r, 0, sizeof r);
        endless_drive_config_t c;
        assert_int_equal(endless_drive_config_default(&c, NODE), ENDLESS_OK);
        c.torque_permille_per_m = 2.0e5;
        c.brake_mode = mode;
        c.heartbeat_ms = 0;
        c.brake_engage_ms = 20;
        c.brake_release_ms = 10;
        assert_int_equal(endless_drive_init(&r.d, &c, 100000.0), ENDLESS_OK);
        clear(&r);
        r.d.load_permille = 300.0;
        assert_true(endless_drive_brake_closed(&r.d)); /* powered up held */
        enable(&r);
        const uint16_t brake_cw =
            mode == ENDLESS_DRIVE_BRAKE_CONTROLWORD ? ENDLESS_DRIVE_CW_BRAKE : 0u;
        if (mode == ENDLESS_DRIVE_BRAKE_OUTPUT) {
            assert_int_equal(sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_DRIVE_OD_DIGITAL_OUTPUTS, 1,
                                 4, ENDLESS_DRIVE_DO_BRAKE)
                                 .cmd,
                             ENDLESS_SDO_DOWNLOAD_RSP);
            assert_int_equal(read_obj(&r, ENDLESS_DRIVE_OD_DIGITAL_OUTPUTS, 1),
                             ENDLESS_DRIVE_DO_BRAKE);
            r.t_us += 2000u;
            do_sync(&r);
            assert_true(endless_drive_brake_closed(&r.d)); /* still applied by its output */
            assert_int_equal(
                sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_DRIVE_OD_DIGITAL_OUTPUTS, 1, 4, 0).cmd,
                ENDLESS_SDO_DOWNLOAD_RSP);
        }
        rpdo(&r, ENDLESS_CIA402_CW_ENABLE_OPERATION, 100000, -300);
        sync_for(&r, 10); /* 20 ms: released after 10 */
        assert_false(endless_drive_brake_closed(&r.d));
        const uint32_t moved_before = r.d.stats.moved_braked;
        /* apply, then power off at once: the brake is not closed yet, the winch runs out */
        if (mode == ENDLESS_DRIVE_BRAKE_OUTPUT) {
            assert_int_equal(sdo(&r, ENDLESS_SDO_DOWNLOAD_REQ, ENDLESS_DRIVE_OD_DIGITAL_OUTPUTS, 1,
                                 4, ENDLESS_DRIVE_DO_BRAKE)
                                 .cmd,
                             ENDLESS_SDO_DOWNLOAD_RSP);
        }
        rpdo(&r, (uint16_t)(ENDLESS_CIA402_CW_SHUTDOWN | brake_cw), 100000, 0);
        const double p0 = r.d.pos_cnt;
        sync_for(&r, 5); /* 10 ms of the 20 ms engage time */
        assert_true(r.d.stats.unbraked_off > 0u);
        assert_true(r.d.pos_cnt > p0 + 1.0);
        sync_for(&r, 10);
        assert_true(endless_drive_brake_closed(&r.d));
        const double p1 = r.d.pos_cnt;
        sync_for(&r, 10);
        assert_true(r.d.pos_cnt == p1); /* held */
        assert_int_equal(r.d.stats.moved_braked, moved_before);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_init_checks),
        cmocka_unit_test(test_nmt_heartbeat),
        cmocka_unit_test(test_reset_node),
        cmocka_unit_test(test_sdo_server),
        cmocka_unit_test(test_state_machine),
        cmocka_unit_test(test_csp_ideal),
        cmocka_unit_test(test_csp_limits),
        cmocka_unit_test(test_emcy_fault_reset),
        cmocka_unit_test(test_quick_stop),
        cmocka_unit_test(test_hooks),
        cmocka_unit_test(test_late_tpdo),
        cmocka_unit_test(test_pdo_mapping),
        cmocka_unit_test(test_heartbeat_consumer),
        cmocka_unit_test(test_feedforward_sign),
        cmocka_unit_test(test_brake),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
