/* Linux frame <-> core frame conversion of endless-fw (firmware/port/linux/canframe.h). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>
#include <linux/can/error.h>

#include "canframe.h"

static void test_classic_roundtrip(void **state)
{
    (void)state;
    struct canfd_frame lf;
    memset(&lf, 0, sizeof lf);
    lf.can_id = 0x185;
    lf.len = 8;
    for (uint8_t i = 0; i < 8; ++i) {
        lf.data[i] = (uint8_t)(0xA0 + i);
    }
    endless_can_frame_t f;
    assert_int_equal(endless_port_frame_from_linux(&lf, 0, &f), ENDLESS_OK);
    assert_int_equal(f.id, 0x185);
    assert_int_equal(f.len, 8);
    assert_int_equal(f.flags, 0);
    assert_memory_equal(f.data, lf.data, 8);
    struct canfd_frame back;
    int fd = -1;
    assert_int_equal(endless_port_frame_to_linux(&f, &back, &fd), ENDLESS_OK);
    assert_int_equal(fd, 0);
    assert_int_equal(back.can_id, 0x185);
    assert_int_equal(back.len, 8);
    assert_memory_equal(back.data, lf.data, 8);
}

static void test_fd_and_brs(void **state)
{
    (void)state;
    endless_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = 0x201;
    f.len = 12;
    f.flags = ENDLESS_CAN_FLAG_FD | ENDLESS_CAN_FLAG_BRS;
    f.data[11] = 0x5A;
    struct canfd_frame lf;
    int fd = 0;
    assert_int_equal(endless_port_frame_to_linux(&f, &lf, &fd), ENDLESS_OK);
    assert_int_equal(fd, 1);
    assert_int_equal(lf.flags & CANFD_BRS, CANFD_BRS);
    assert_int_equal(lf.len, 12);
    assert_int_equal(lf.data[11], 0x5A);
    endless_can_frame_t g;
    assert_int_equal(endless_port_frame_from_linux(&lf, 1, &g), ENDLESS_OK);
    assert_int_equal(g.flags, ENDLESS_CAN_FLAG_FD | ENDLESS_CAN_FLAG_BRS);
    assert_int_equal(g.len, 12);
    /* 12 bytes cannot go as a classic frame */
    f.flags = 0;
    assert_int_equal(endless_port_frame_to_linux(&f, &lf, &fd), ENDLESS_E_RANGE);
}

static void test_error_frames(void **state)
{
    (void)state;
    struct canfd_frame lf;
    memset(&lf, 0, sizeof lf);
    lf.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_CRTL;
    lf.len = CAN_ERR_DLC;
    lf.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
    endless_can_frame_t f;
    assert_int_equal(endless_port_frame_from_linux(&lf, 0, &f), ENDLESS_OK);
    assert_int_equal(f.flags, ENDLESS_CAN_FLAG_ERR);
    assert_int_equal(f.id, ENDLESS_CAN_ERR_BUSOFF | ENDLESS_CAN_ERR_CRTL);
    assert_int_equal(f.data[1], CAN_ERR_CRTL_TX_PASSIVE);
    /* the core's error class bits are Linux's */
    assert_int_equal(ENDLESS_CAN_ERR_BUSOFF, CAN_ERR_BUSOFF);
    assert_int_equal(ENDLESS_CAN_ERR_CRTL, CAN_ERR_CRTL);
    assert_int_equal(ENDLESS_CAN_ERR_PROT, CAN_ERR_PROT);
    assert_int_equal(ENDLESS_CAN_ERR_RESTARTED, CAN_ERR_RESTARTED);
    /* an error frame goes out as one (the simulator injects them), never as FD */
    struct canfd_frame out;
    int fd = 1;
    assert_int_equal(endless_port_frame_to_linux(&f, &out, &fd), ENDLESS_OK);
    assert_int_equal(out.can_id, CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_CRTL);
    assert_int_equal(out.len, CAN_ERR_DLC);
    assert_int_equal(out.data[1], CAN_ERR_CRTL_TX_PASSIVE);
    assert_int_equal(fd, 0);
    f.flags |= ENDLESS_CAN_FLAG_FD;
    assert_int_equal(endless_port_frame_to_linux(&f, &out, &fd), ENDLESS_E_RANGE);
    f.flags = ENDLESS_CAN_FLAG_ERR;
    f.id = CAN_ERR_MASK + 1u;
    assert_int_equal(endless_port_frame_to_linux(&f, &out, &fd), ENDLESS_E_RANGE);
}

static void test_refusals(void **state)
{
    (void)state;
    struct canfd_frame lf;
    memset(&lf, 0, sizeof lf);
    endless_can_frame_t f, keep;
    memset(&keep, 0x77, sizeof keep);
    f = keep;
    lf.can_id = CAN_EFF_FLAG | 0x185; /* extended format: endless uses none */
    lf.len = 8;
    assert_int_equal(endless_port_frame_from_linux(&lf, 0, &f), ENDLESS_E_RANGE);
    assert_memory_equal(&f, &keep, sizeof f); /* untouched */
    lf.can_id = 0x185;
    lf.len = 9; /* bad classic length */
    assert_int_equal(endless_port_frame_from_linux(&lf, 0, &f), ENDLESS_E_RANGE);
    lf.can_id = 0x701 | CAN_RTR_FLAG;
    lf.len = 0;
    assert_int_equal(endless_port_frame_from_linux(&lf, 0, &f), ENDLESS_OK);
    assert_int_equal(f.flags, ENDLESS_CAN_FLAG_RTR);
    memset(&f, 0, sizeof f);
    f.id = 0x800; /* beyond 11 bits */
    int fd = 0;
    assert_int_equal(endless_port_frame_to_linux(&f, &lf, &fd), ENDLESS_E_RANGE);
    assert_int_equal(endless_port_frame_to_linux(NULL, &lf, &fd), ENDLESS_E_ARG);
    assert_int_equal(endless_port_frame_from_linux(NULL, 0, &f), ENDLESS_E_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_classic_roundtrip),
        cmocka_unit_test(test_fd_and_brs),
        cmocka_unit_test(test_error_frames),
        cmocka_unit_test(test_refusals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
