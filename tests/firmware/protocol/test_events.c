/* The event text table of the protocol library (endless/protocol/events.h): every template
 * formats without an unknown placeholder, every code has a plain text, and the texts are the
 * lines a person read before events became numbers. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "endless/protocol/events.h"
#include "endless/status.h"

static const char *text(const endless_fw_event_t *e)
{
    static char buf[160];
    const char *names[3] = {"can0", "can1", "can2"};
    (void)endless_fw_event_text(e, names, 3, buf, sizeof buf);
    return buf;
}

static endless_fw_event_t ev(int code, uint8_t detail)
{
    endless_fw_event_t e;
    memset(&e, 0, sizeof e);
    e.code = (int16_t)code;
    e.detail = detail;
    e.cable = 3;
    e.bus = 1;
    e.node = 4;
    return e;
}

static void test_every_template_formats(void **state)
{
    (void)state;
    size_t n = 0;
    const endless_fw_event_template_t *t = endless_fw_event_templates(&n);
    assert_true(n > 40);
    for (size_t k = 0; k < n; k++) {
        endless_fw_event_t e = ev(t[k].code, t[k].detail);
        const char *s = text(&e);
        if (strstr(s, "{?}") != NULL || strchr(s, '{') != NULL) {
            fail_msg("code %d detail %u: '%s' from '%s'", t[k].code, t[k].detail, s, t[k].text);
        }
        assert_true(strlen(s) > 3);
        /* no two entries for the same (code, detail) */
        for (size_t j = 0; j < k; j++) {
            assert_false(t[j].code == t[k].code && t[j].detail == t[k].detail);
        }
    }
}

static void test_every_code_has_a_text(void **state)
{
    (void)state;
    for (int code = 1; code < 200; code++) {
        const char *name = endless_fw_event_str((endless_fw_event_code_t)code);
        if (strcmp(name, "unknown") == 0) {
            continue;
        }
        size_t n = 0;
        const endless_fw_event_template_t *t = endless_fw_event_templates(&n);
        int found = 0;
        for (size_t k = 0; k < n; k++) {
            found |= t[k].code == code;
        }
        if (!found) {
            fail_msg("code %d (%s) has no template", code, name);
        }
    }
    for (int s = 0; s < ENDLESS_FW_STATE_COUNT; s++) {
        assert_string_not_equal(endless_fw_state_str((endless_fw_state_t)s), "unknown");
    }
    assert_string_equal(endless_fw_state_str((endless_fw_state_t)ENDLESS_FW_STATE_COUNT),
                        "unknown");
}

static void test_texts(void **state)
{
    (void)state;
    endless_fw_event_t e = ev(ENDLESS_FW_EV_STATE, 0);
    e.state = ENDLESS_FW_STATE_FAULT;
    e.value = ENDLESS_FW_STATE_RUNNING;
    assert_string_equal(text(&e), "RUNNING -> FAULT");

    e = ev(ENDLESS_FW_EV_SDO, 0);
    e.value = 0x06020000;
    e.limit = 0x60C2;
    e.aux[0] = 2;
    assert_string_equal(text(&e),
                        "cable 4: node 4 aborted SDO transfer 0x60C2:02 (abort code 0x06020000)");

    e = ev(ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_POSITION);
    e.aux[0] = 83;
    e.value = 3.32;
    e.arg = 2;
    e.aux[1] = 1.262;
    e.aux[3] = 1.5;
    assert_string_equal(
        text(&e),
        "sample 83 at t=3.320 s: position (1.262, 0.000, 1.500) m outside the workspace map");

    /* a small angle keeps its digits (issue 18, finding 12: 0.0002 rad read "0.0000 rad") */
    e = ev(ENDLESS_FW_EV_TRAJ_REFUSED, ENDLESS_FW_DETAIL_REFUSED_ORIENTATION);
    e.aux[0] = 7;
    e.value = 0.014;
    e.arg = 0;
    e.aux[1] = 2e-05;
    assert_string_equal(text(&e),
                        "sample 7 at t=0.014 s: roll 2e-05 rad outside the maps' orientation set");

    e = ev(ENDLESS_FW_EV_BUS_OFF, 0);
    e.bus = 2;
    assert_string_equal(text(&e), "bus 2 (can2) is bus-off");

    e = ev(ENDLESS_FW_EV_IK, 0);
    e.arg = ENDLESS_E_SINGULAR;
    char want[96] = "inverse kinematics: ";
    strcat(want, endless_status_str(ENDLESS_E_SINGULAR));
    assert_string_equal(text(&e), want);

    e = ev(ENDLESS_FW_EV_COMMAND_IGNORED, 0);
    e.value = 4;
    e.state = ENDLESS_FW_STATE_READY;
    assert_string_equal(text(&e), "fault reset ignored in READY");

    /* truncation: the length of the whole text is returned, the buffer always terminated */
    char small[8];
    e = ev(ENDLESS_FW_EV_TRACKING, 0);
    const size_t len = endless_fw_event_text(&e, NULL, 0, small, sizeof small);
    assert_true(len > sizeof small);
    assert_int_equal(strlen(small), sizeof small - 1);
    assert_int_equal(endless_fw_event_text(NULL, NULL, 0, small, sizeof small), 0);
    assert_string_equal(small, "");
    /* an unknown code prints its name */
    e = ev(99, 0);
    assert_string_equal(text(&e), "unknown");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_template_formats),
        cmocka_unit_test(test_every_code_has_a_text),
        cmocka_unit_test(test_texts),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
