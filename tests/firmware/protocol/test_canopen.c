/* canopen.h: byte-exact frames against hand-written vectors, the classifier, the CiA 402
 * statusword masks and drive transitions, frame bit times. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "endless/protocol/canopen.h"

static void expect_bytes(const endless_can_frame_t *f, uint32_t id, uint8_t len,
                         const uint8_t *want)
{
    assert_int_equal(f->id, id);
    assert_int_equal(f->len, len);
    assert_memory_equal(f->data, want, len);
    for (int k = len; k < ENDLESS_CAN_MAX_DLEN; k++) {
        assert_int_equal(f->data[k], 0);
    }
}

static void test_rpdo1(void **state)
{
    (void)state;
    endless_can_frame_t f;
    /* node 5: controlword 0x000F, target -2 (0xFFFFFFFE), torque offset -1000 (0xFC18) */
    endless_canopen_rpdo1_t v = {0x000F, -2, -1000};
    assert_int_equal(endless_canopen_encode_rpdo1(5, &v, 0, &f), ENDLESS_OK);
    const uint8_t want[8] = {0x0F, 0x00, 0xFE, 0xFF, 0xFF, 0xFF, 0x18, 0xFC};
    expect_bytes(&f, 0x205, 8, want);
    assert_int_equal(f.flags, 0);
    /* 0x12345678 counts, +1000 per mille, node 127, FD flag */
    endless_canopen_rpdo1_t w = {0x0080, 0x12345678, 1000};
    assert_int_equal(endless_canopen_encode_rpdo1(127, &w, 1, &f), ENDLESS_OK);
    const uint8_t want2[8] = {0x80, 0x00, 0x78, 0x56, 0x34, 0x12, 0xE8, 0x03};
    expect_bytes(&f, 0x27F, 8, want2);
    assert_int_equal(f.flags, ENDLESS_CAN_FLAG_FD);
    endless_canopen_rpdo1_t back;
    uint8_t node = 0;
    assert_int_equal(endless_canopen_decode_rpdo1(&f, &node, &back), ENDLESS_OK);
    assert_int_equal(node, 127);
    assert_int_equal(back.controlword, 0x0080);
    assert_int_equal(back.target_pos_cnt, 0x12345678);
    assert_int_equal(back.torque_offset_permille, 1000);
    /* range and arguments */
    endless_can_frame_t g;
    memset(&g, 0xAB, sizeof g);
    endless_canopen_rpdo1_t bad = {0x000F, 0, 1001};
    assert_int_equal(endless_canopen_encode_rpdo1(5, &bad, 0, &g), ENDLESS_E_RANGE);
    bad.torque_offset_permille = -1001;
    assert_int_equal(endless_canopen_encode_rpdo1(5, &bad, 0, &g), ENDLESS_E_RANGE);
    assert_int_equal(g.id, 0xABABABABu); /* untouched */
    assert_int_equal(endless_canopen_encode_rpdo1(0, &v, 0, &g), ENDLESS_E_ARG);
    assert_int_equal(endless_canopen_encode_rpdo1(128, &v, 0, &g), ENDLESS_E_ARG);
    assert_int_equal(endless_canopen_encode_rpdo1(5, NULL, 0, &g), ENDLESS_E_ARG);
    /* decode refuses a short frame and a TPDO id */
    f.len = 7;
    assert_int_equal(endless_canopen_decode_rpdo1(&f, &node, &back), ENDLESS_E_RANGE);
    f.len = 8;
    f.id = 0x185;
    assert_int_equal(endless_canopen_decode_rpdo1(&f, &node, &back), ENDLESS_E_RANGE);
}

static void test_tpdo1(void **state)
{
    (void)state;
    endless_can_frame_t f;
    endless_canopen_tpdo1_t v = {0x0637, -123456, -5};
    assert_int_equal(endless_canopen_encode_tpdo1(12, &v, 0, &f), ENDLESS_OK);
    /* -123456 = 0xFFFE1DC0, -5 = 0xFFFB */
    const uint8_t want[8] = {0x37, 0x06, 0xC0, 0x1D, 0xFE, 0xFF, 0xFB, 0xFF};
    expect_bytes(&f, 0x18C, 8, want);
    endless_canopen_tpdo1_t back;
    uint8_t node = 0;
    assert_int_equal(endless_canopen_decode_tpdo1(&f, &node, &back), ENDLESS_OK);
    assert_int_equal(node, 12);
    assert_int_equal(back.statusword, 0x0637);
    assert_int_equal(back.actual_pos_cnt, -123456);
    assert_int_equal(back.torque_actual_permille, -5);
    f.flags = ENDLESS_CAN_FLAG_RTR;
    assert_int_equal(endless_canopen_decode_tpdo1(&f, &node, &back), ENDLESS_E_RANGE);
}

static void test_nmt_sync_heartbeat_emcy(void **state)
{
    (void)state;
    endless_can_frame_t f;
    assert_int_equal(endless_canopen_encode_nmt(ENDLESS_CANOPEN_NMT_START, 7, &f), ENDLESS_OK);
    const uint8_t nmt[2] = {0x01, 0x07};
    expect_bytes(&f, 0x000, 2, nmt);
    assert_int_equal(endless_canopen_encode_nmt(ENDLESS_CANOPEN_NMT_RESET_COMM, 0, &f), ENDLESS_OK);
    const uint8_t nmt2[2] = {0x82, 0x00};
    expect_bytes(&f, 0x000, 2, nmt2);
    uint8_t cmd = 0, node = 0;
    assert_int_equal(endless_canopen_decode_nmt(&f, &cmd, &node), ENDLESS_OK);
    assert_int_equal(cmd, 0x82);
    assert_int_equal(node, 0);
    assert_int_equal(endless_canopen_encode_nmt(0x03, 7, &f), ENDLESS_E_ARG);
    assert_int_equal(endless_canopen_encode_nmt(0x01, 128, &f), ENDLESS_E_ARG);

    assert_int_equal(endless_canopen_encode_sync(0, &f), ENDLESS_OK);
    expect_bytes(&f, 0x080, 0, nmt);

    assert_int_equal(endless_canopen_encode_heartbeat(3, ENDLESS_CANOPEN_HB_OPERATIONAL, &f),
                     ENDLESS_OK);
    const uint8_t hb[1] = {0x05};
    expect_bytes(&f, 0x703, 1, hb);
    uint8_t s = 0;
    f.data[0] = 0xFF; /* toggle bit + 0x7F pre-operational */
    assert_int_equal(endless_canopen_decode_heartbeat(&f, &node, &s), ENDLESS_OK);
    assert_int_equal(node, 3);
    assert_int_equal(s, 0x7F);
    assert_int_equal(endless_canopen_encode_heartbeat(3, 0x06, &f), ENDLESS_E_ARG);

    endless_canopen_emcy_t e = {0x8611, 0x81, {1, 2, 3, 4, 5}};
    assert_int_equal(endless_canopen_encode_emcy(9, &e, &f), ENDLESS_OK);
    const uint8_t em[8] = {0x11, 0x86, 0x81, 1, 2, 3, 4, 5};
    expect_bytes(&f, 0x089, 8, em);
    endless_canopen_emcy_t eb;
    assert_int_equal(endless_canopen_decode_emcy(&f, &node, &eb), ENDLESS_OK);
    assert_int_equal(node, 9);
    assert_int_equal(eb.error_code, 0x8611);
    assert_int_equal(eb.error_register, 0x81);
    assert_memory_equal(eb.manufacturer, e.manufacturer, 5);
}

static void test_sdo(void **state)
{
    (void)state;
    endless_can_frame_t f;
    /* write 0x6060:00 = 8 (1 byte): 2F 60 60 00 08 00 00 00 */
    endless_sdo_t s = {ENDLESS_SDO_DOWNLOAD_REQ, 0x6060, 0, 1, 8};
    assert_int_equal(endless_canopen_encode_sdo(4, 1, &s, &f), ENDLESS_OK);
    const uint8_t w1[8] = {0x2F, 0x60, 0x60, 0x00, 0x08, 0, 0, 0};
    expect_bytes(&f, 0x604, 8, w1);
    /* write 0x1017:00 = 50 (2 bytes): 2B 17 10 00 32 00 00 00 */
    endless_sdo_t s2 = {ENDLESS_SDO_DOWNLOAD_REQ, 0x1017, 0, 2, 50};
    assert_int_equal(endless_canopen_encode_sdo(4, 1, &s2, &f), ENDLESS_OK);
    const uint8_t w2[8] = {0x2B, 0x17, 0x10, 0x00, 0x32, 0x00, 0, 0};
    expect_bytes(&f, 0x604, 8, w2);
    /* write 0x60C2:02 = -3 as i8 (0xFD): 2F C2 60 02 FD 00 00 00 */
    endless_sdo_t s3 = {ENDLESS_SDO_DOWNLOAD_REQ, 0x60C2, 2, 1, 0xFD};
    assert_int_equal(endless_canopen_encode_sdo(4, 1, &s3, &f), ENDLESS_OK);
    const uint8_t w3[8] = {0x2F, 0xC2, 0x60, 0x02, 0xFD, 0, 0, 0};
    expect_bytes(&f, 0x604, 8, w3);
    /* 4 bytes: 23 */
    endless_sdo_t s4 = {ENDLESS_SDO_DOWNLOAD_REQ, 0x607A, 0, 4, 0xDEADBEEF};
    assert_int_equal(endless_canopen_encode_sdo(4, 1, &s4, &f), ENDLESS_OK);
    const uint8_t w4[8] = {0x23, 0x7A, 0x60, 0x00, 0xEF, 0xBE, 0xAD, 0xDE};
    expect_bytes(&f, 0x604, 8, w4);
    uint8_t node = 0, dir = 0;
    endless_sdo_t back;
    assert_int_equal(endless_canopen_decode_sdo(&f, &node, &dir, &back), ENDLESS_OK);
    assert_int_equal(dir, 1);
    assert_int_equal(back.cmd, ENDLESS_SDO_DOWNLOAD_REQ);
    assert_int_equal(back.size, 4);
    assert_int_equal(back.value, 0xDEADBEEFu);
    /* response 60 60 60 00 00 00 00 00 on 0x584 */
    endless_sdo_t r = {ENDLESS_SDO_DOWNLOAD_RSP, 0x6060, 0, 0, 0};
    assert_int_equal(endless_canopen_encode_sdo(4, 0, &r, &f), ENDLESS_OK);
    const uint8_t rsp[8] = {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0};
    expect_bytes(&f, 0x584, 8, rsp);
    assert_int_equal(endless_canopen_decode_sdo(&f, &node, &dir, &back), ENDLESS_OK);
    assert_int_equal(dir, 0);
    assert_int_equal(back.cmd, ENDLESS_SDO_DOWNLOAD_RSP);
    assert_int_equal(back.index, 0x6060);
    /* abort 80 17 10 00 30 00 09 06 */
    endless_sdo_t a = {ENDLESS_SDO_ABORT, 0x1017, 0, 0, ENDLESS_CANOPEN_SDO_ABORT_VALUE_RANGE};
    assert_int_equal(endless_canopen_encode_sdo(4, 0, &a, &f), ENDLESS_OK);
    const uint8_t ab[8] = {0x80, 0x17, 0x10, 0x00, 0x30, 0x00, 0x09, 0x06};
    expect_bytes(&f, 0x584, 8, ab);
    assert_int_equal(endless_canopen_decode_sdo(&f, &node, &dir, &back), ENDLESS_OK);
    assert_int_equal(back.cmd, ENDLESS_SDO_ABORT);
    assert_int_equal(back.value, 0x06090030u);
    /* upload: request 40, answer 4B (2 bytes) */
    endless_sdo_t u = {ENDLESS_SDO_UPLOAD_RSP, 0x6041, 0, 2, 0x0237};
    assert_int_equal(endless_canopen_encode_sdo(4, 0, &u, &f), ENDLESS_OK);
    const uint8_t up[8] = {0x4B, 0x41, 0x60, 0x00, 0x37, 0x02, 0, 0};
    expect_bytes(&f, 0x584, 8, up);
    /* refusals: value wider than size, wrong direction, segmented transfer */
    endless_sdo_t wide = {ENDLESS_SDO_DOWNLOAD_REQ, 0x6060, 0, 1, 0x100};
    assert_int_equal(endless_canopen_encode_sdo(4, 1, &wide, &f), ENDLESS_E_ARG);
    assert_int_equal(endless_canopen_encode_sdo(4, 0, &s, &f), ENDLESS_E_ARG);
    assert_int_equal(endless_canopen_encode_sdo(4, 1, &r, &f), ENDLESS_E_ARG);
    endless_canopen_encode_sdo(4, 1, &s, &f);
    f.data[0] = 0x21; /* segmented download initiate */
    assert_int_equal(endless_canopen_decode_sdo(&f, &node, &dir, &back), ENDLESS_E_RANGE);
}

static void test_classify(void **state)
{
    (void)state;
    const struct {
        uint32_t id;
        uint8_t flags;
        endless_canopen_kind_t kind;
        uint8_t node;
    } cases[] = {
        {0x000, 0, ENDLESS_CANOPEN_KIND_NMT, 0},
        {0x080, 0, ENDLESS_CANOPEN_KIND_SYNC, 0},
        {0x081, 0, ENDLESS_CANOPEN_KIND_EMCY, 1},
        {0x0FF, 0, ENDLESS_CANOPEN_KIND_EMCY, 127},
        {0x180, 0, ENDLESS_CANOPEN_KIND_UNKNOWN, 0},
        {0x18A, 0, ENDLESS_CANOPEN_KIND_TPDO1, 10},
        {0x20A, 0, ENDLESS_CANOPEN_KIND_RPDO1, 10},
        {0x58A, 0, ENDLESS_CANOPEN_KIND_SDO_TX, 10},
        {0x60A, 0, ENDLESS_CANOPEN_KIND_SDO_RX, 10},
        {0x70A, 0, ENDLESS_CANOPEN_KIND_HEARTBEAT, 10},
        {0x280, 0, ENDLESS_CANOPEN_KIND_UNKNOWN, 0},
        {0x18A, ENDLESS_CAN_FLAG_RTR, ENDLESS_CANOPEN_KIND_UNKNOWN, 0},
        {0x040, ENDLESS_CAN_FLAG_ERR, ENDLESS_CANOPEN_KIND_ERROR, 0},
        {0x800, 0, ENDLESS_CANOPEN_KIND_UNKNOWN, 0},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        endless_can_frame_t f;
        memset(&f, 0, sizeof f);
        f.id = cases[k].id;
        f.flags = cases[k].flags;
        endless_canopen_kind_t kind = ENDLESS_CANOPEN_KIND_UNKNOWN;
        uint8_t node = 99;
        assert_int_equal(endless_canopen_classify(&f, &kind, &node), ENDLESS_OK);
        assert_int_equal(kind, cases[k].kind);
        assert_int_equal(node, cases[k].node);
    }
    assert_int_equal(endless_canopen_classify(NULL, NULL, NULL), ENDLESS_E_ARG);
    assert_string_equal(endless_canopen_kind_str(ENDLESS_CANOPEN_KIND_TPDO1), "TPDO1");
}

static void test_statusword(void **state)
{
    (void)state;
    /* CiA 402 masks: extra bits (warning, remote, target reached, ...) do not change the state */
    assert_int_equal(endless_cia402_decode_statusword(0x0000), ENDLESS_CIA402_NOT_READY);
    assert_int_equal(endless_cia402_decode_statusword(0x0250), ENDLESS_CIA402_SWITCH_ON_DISABLED);
    assert_int_equal(endless_cia402_decode_statusword(0x0231), ENDLESS_CIA402_READY_TO_SWITCH_ON);
    assert_int_equal(endless_cia402_decode_statusword(0x0233), ENDLESS_CIA402_SWITCHED_ON);
    assert_int_equal(endless_cia402_decode_statusword(0x1637), ENDLESS_CIA402_OPERATION_ENABLED);
    assert_int_equal(endless_cia402_decode_statusword(0x0217), ENDLESS_CIA402_QUICK_STOP_ACTIVE);
    assert_int_equal(endless_cia402_decode_statusword(0x021F),
                     ENDLESS_CIA402_FAULT_REACTION_ACTIVE);
    assert_int_equal(endless_cia402_decode_statusword(0x0218), ENDLESS_CIA402_FAULT);
    assert_int_equal(endless_cia402_decode_statusword(0x0208), ENDLESS_CIA402_FAULT);
    assert_int_equal(endless_cia402_decode_statusword(0x0001), ENDLESS_CIA402_UNKNOWN);
    for (int s = ENDLESS_CIA402_NOT_READY; s <= ENDLESS_CIA402_FAULT; s++) {
        assert_int_equal(endless_cia402_decode_statusword(
                             endless_cia402_statusword_of((endless_cia402_state_t)s)),
                         s);
    }
}

static void test_transitions(void **state)
{
    (void)state;
    /* the enable sequence, quick stop, disable voltage, fault and fault reset edge */
    endless_cia402_state_t s = ENDLESS_CIA402_SWITCH_ON_DISABLED;
    s = endless_cia402_next(s, 0, ENDLESS_CIA402_CW_SWITCH_ON); /* not allowed from here */
    assert_int_equal(s, ENDLESS_CIA402_SWITCH_ON_DISABLED);
    s = endless_cia402_next(s, 0, ENDLESS_CIA402_CW_SHUTDOWN);
    assert_int_equal(s, ENDLESS_CIA402_READY_TO_SWITCH_ON);
    s = endless_cia402_next(s, 6, ENDLESS_CIA402_CW_SWITCH_ON);
    assert_int_equal(s, ENDLESS_CIA402_SWITCHED_ON);
    s = endless_cia402_next(s, 7, ENDLESS_CIA402_CW_ENABLE_OPERATION);
    assert_int_equal(s, ENDLESS_CIA402_OPERATION_ENABLED);
    s = endless_cia402_next(s, 15, ENDLESS_CIA402_CW_QUICK_STOP);
    assert_int_equal(s, ENDLESS_CIA402_QUICK_STOP_ACTIVE);
    s = endless_cia402_next(s, 2, ENDLESS_CIA402_CW_DISABLE_VOLTAGE);
    assert_int_equal(s, ENDLESS_CIA402_SWITCH_ON_DISABLED);
    assert_int_equal(
        endless_cia402_next(ENDLESS_CIA402_OPERATION_ENABLED, 15, ENDLESS_CIA402_CW_SHUTDOWN),
        ENDLESS_CIA402_READY_TO_SWITCH_ON);
    assert_int_equal(
        endless_cia402_next(ENDLESS_CIA402_OPERATION_ENABLED, 15, ENDLESS_CIA402_CW_SWITCH_ON),
        ENDLESS_CIA402_SWITCHED_ON);
    assert_int_equal(endless_cia402_next(ENDLESS_CIA402_SWITCHED_ON, 7, ENDLESS_CIA402_CW_SHUTDOWN),
                     ENDLESS_CIA402_READY_TO_SWITCH_ON);
    /* fault reset acts on the rising edge only */
    assert_int_equal(endless_cia402_next(ENDLESS_CIA402_FAULT, 0x80, 0x80), ENDLESS_CIA402_FAULT);
    assert_int_equal(endless_cia402_next(ENDLESS_CIA402_FAULT, 0x02, 0x80),
                     ENDLESS_CIA402_SWITCH_ON_DISABLED);
    assert_int_equal(endless_cia402_next(ENDLESS_CIA402_FAULT, 0x00, 0x0F), ENDLESS_CIA402_FAULT);
    assert_string_equal(endless_cia402_state_str(ENDLESS_CIA402_OPERATION_ENABLED),
                        "operation enabled");
}

static void test_bits(void **state)
{
    (void)state;
    assert_int_equal(endless_canopen_frame_bits(0), 55);
    assert_int_equal(endless_canopen_frame_bits(8), 135);
    assert_int_equal(endless_canopen_frame_bits(1), 65); /* 44 + 8 + 10 + 3 */
    assert_int_equal(endless_canopen_frame_bits(9), 0);
    /* FD, 8 bytes, 1 Mbit/s nominal, 5 Mbit/s data: 34 nominal bits (34 us) + data phase
     * 69 + 17 + 4 + 17 + 6 = 113 bits -> 22.6 us -> 56.6 us */
    const uint64_t ns = endless_canopen_fd_frame_ns(8, 1000000, 5000000);
    assert_int_equal(ns, 34000 + 22600);
    /* without bit-rate switch the FD frame is longer than the classic one */
    assert_true(endless_canopen_fd_frame_ns(8, 1000000, 1000000) > 135000);
    assert_int_equal(endless_canopen_fd_frame_ns(9, 1000000, 1000000), 0);
    assert_int_equal(endless_canopen_fd_frame_ns(8, 0, 1000000), 0);
}

/* the PDO1 configuration of the start-up, byte by byte (docs/can-protocol.md steps 6-13) */
static void test_pdo1_config(void **state)
{
    (void)state;
    static const uint8_t want[8][8] = {
        {0x23, 0x00, 0x14, 0x01, 0x05, 0x02, 0x00, 0x80}, /* 0x1400:01 = 0x80000205 */
        {0x2F, 0x00, 0x16, 0x00, 0x00, 0x00, 0x00, 0x00}, /* 0x1600:00 = 0 */
        {0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60}, /* 0x6040, 16 bits */
        {0x23, 0x00, 0x16, 0x02, 0x20, 0x00, 0x7A, 0x60}, /* 0x607A, 32 bits */
        {0x23, 0x00, 0x16, 0x03, 0x10, 0x00, 0xB2, 0x60}, /* 0x60B2, 16 bits */
        {0x2F, 0x00, 0x16, 0x00, 0x03, 0x00, 0x00, 0x00}, /* count 3 */
        {0x2F, 0x00, 0x14, 0x02, 0x01, 0x00, 0x00, 0x00}, /* type 1 */
        {0x23, 0x00, 0x14, 0x01, 0x05, 0x02, 0x00, 0x00}, /* 0x205: valid */
    };
    for (uint8_t k = 0; k < ENDLESS_CANOPEN_PDO1_CONFIG_STEPS; k++) {
        endless_sdo_t s;
        endless_can_frame_t f;
        assert_int_equal(endless_canopen_pdo1_config(5, 0, 0, k, &s), ENDLESS_OK);
        assert_int_equal(endless_canopen_encode_sdo(5, 1, &s, &f), ENDLESS_OK);
        assert_int_equal(f.id, 0x605);
        assert_memory_equal(f.data, want[k], 8);
    }
    endless_sdo_t s;
    assert_int_equal(endless_canopen_pdo1_config(5, 1, 7, 6, &s), ENDLESS_OK);
    assert_true(s.index == 0x1800 && s.subindex == 2 && s.value == 7);
    assert_int_equal(endless_canopen_pdo1_config(5, 1, 1, 3, &s), ENDLESS_OK);
    assert_true(s.index == 0x1A00 && s.subindex == 2 && s.value == 0x60640020u);
    assert_int_equal(endless_canopen_pdo1_config(5, 1, 1, 0, &s), ENDLESS_OK);
    assert_int_equal(s.value, 0x80000185u);
    assert_int_equal(endless_canopen_pdo1_config(5, 0, 1, 8, &s), ENDLESS_E_ARG);
    assert_int_equal(endless_canopen_pdo1_config(0, 0, 1, 0, &s), ENDLESS_E_ARG);
    assert_int_equal(endless_canopen_pdo1_config(5, 0, 1, 0, NULL), ENDLESS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rpdo1),
        cmocka_unit_test(test_tpdo1),
        cmocka_unit_test(test_nmt_sync_heartbeat_emcy),
        cmocka_unit_test(test_sdo),
        cmocka_unit_test(test_classify),
        cmocka_unit_test(test_statusword),
        cmocka_unit_test(test_transitions),
        cmocka_unit_test(test_bits),
        cmocka_unit_test(test_pdo1_config),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
